"""Drawing PAGs (with endpoint marks), resolved DAGs and TSCF-coloured trajectories.

Used by the overtaking study (the paper's Figures 3 and 4) and usable for any analysis
record of the causal module.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

SHORT_RULES = {
    "o-> taken as ->": "o-> as ->",
    "o-o oriented by temporal order": "o-o: temporal",
    "--- oriented by temporal order": "---: temporal",
    "points into the outcome": "into R",
    "directed in the PAG": "-->",
    "--o: tail at the cause": "--o",
}
TSCF_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"]
# after those, dark enough for a node's white name (matplotlib's tab20b / tab20c darkest shades)
MORE_TSCF_COLORS = ["#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd", "#e6550d", "#31a354",
                    "#756bb1", "#636363"]


def tscf_color(i: int) -> str:
    """The colour of the i-th TSCF (or track), cycling after the 18 distinct ones."""
    colors = TSCF_COLORS + MORE_TSCF_COLORS
    return colors[i % len(colors)]
NODE_R = 0.09


def layout(names: list[str], outcome: str) -> dict[str, np.ndarray]:
    """TSCFs on an arc in temporal order, the outcome below its centre; more than four
    factors get a taller arc, so that neighbours and the edges between them stay apart."""
    factors = [n for n in names if n != outcome]
    k = len(factors)
    width, height, base, first, span = (1.0, 0.55, 0.35, 0.9, 0.8) if k <= 4 else (1.2, 0.85, 0.1, 0.95, 0.9)
    pos = {}
    for i, n in enumerate(factors):
        ang = math.pi * (first - span * i / max(k - 1, 1))
        pos[n] = np.array([width * math.cos(ang), height * math.sin(ang) + base])
    pos[outcome] = np.array([0.0, -0.45])
    return pos


def _node(ax, p: np.ndarray, name: str, color: str) -> None:
    ax.add_patch(plt.Circle(p, NODE_R, facecolor=color, edgecolor="black", lw=1.2, zorder=3, alpha=0.9))
    ax.text(p[0], p[1], name, ha="center", va="center", fontsize=11, fontweight="bold", zorder=4, color="white")


def _mark(ax, tip: np.ndarray, u: np.ndarray, mark: str) -> None:
    """Draw an endpoint mark at ``tip``; ``u`` points from the edge into the node."""
    if mark == "arrow":
        ax.annotate("", xy=tip, xytext=tip - 0.07 * u,
                    arrowprops={"arrowstyle": "-|>,head_length=0.6,head_width=0.3", "color": "black", "lw": 1.4},
                    zorder=2)
    elif mark == "circle":
        c = tip - 0.022 * u
        ax.add_patch(plt.Circle(c, 0.02, facecolor="white", edgecolor="black", lw=1.3, zorder=2.5))


def draw_pag(ax, pag: list[dict], names: list[str], outcome: str, title: str, colors: dict[str, str],
             notes: dict[str, str] | None = None, readings: dict[str, str] | None = None) -> None:
    """A PAG over ``names`` (the outcome below the factors) with its endpoint marks;
    ``notes`` are written under a node, ``readings`` (what a factor's actions do) beside
    it, outside the arc."""
    pos = layout(names, outcome)
    for e in pag:
        pa, pb = pos[e["a"]], pos[e["b"]]
        u = (pb - pa) / np.linalg.norm(pb - pa)
        a_end, b_end = pa + NODE_R * u, pb - NODE_R * u
        style = "--" if e["mark_a"] == "arrow" and e["mark_b"] == "arrow" else "-"
        ax.plot([a_end[0], b_end[0]], [a_end[1], b_end[1]], style, color="black", lw=1.4, zorder=1)
        _mark(ax, b_end, u, e["mark_b"])
        _mark(ax, a_end, -u, e["mark_a"])
    for n, p in pos.items():
        _node(ax, p, n, colors.get(n, "#444444"))
    _notes(ax, pos, notes)
    _readings(ax, pos, readings, colors)
    _finish(ax, title, wide=bool(readings), reach=max(abs(float(p[0])) for p in pos.values()))
    ax.text(0, -0.78, "marks: o circle (undetermined), > arrowhead, plain end = tail; dashed = <-> (latent)",
            ha="center", fontsize=7.5, color="#333333")


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from point p to the segment a-b."""
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def label_spot(a: np.ndarray, b: np.ndarray, others: list[tuple[np.ndarray, np.ndarray]],
               nodes: list[np.ndarray], placed: list[np.ndarray], offset: float = 0.07) -> np.ndarray:
    """Where to put an edge's label: beside the edge a-b, at the candidate position (along
    the edge, either side) farthest from every other edge, node and label already placed,
    so that no label sits on a crossing."""
    u = (b - a) / np.linalg.norm(b - a)
    normal = np.array([-u[1], u[0]])
    best, best_score = a + 0.5 * (b - a), -np.inf
    for t in (0.5, 0.4, 0.6, 0.3, 0.7, 0.25, 0.75):
        for side in (1.0, -1.0):
            p = a + t * (b - a) + side * offset * normal
            score = min([segment_distance(p, q0, q1) for q0, q1 in others]
                        + [float(np.linalg.norm(p - n)) - NODE_R for n in nodes]
                        + [float(np.linalg.norm(p - q)) - 0.05 for q in placed] + [1.0])
            if score > best_score + 1e-9:
                best, best_score = p, score
    return best


def draw_dag(ax, dag: list[dict], names: list[str], outcome: str, title: str, colors: dict[str, str],
             show_rules: bool = False, notes: dict[str, str] | None = None,
             readings: dict[str, str] | None = None) -> None:
    """A resolved DAG over ``names`` with each edge's strength (and, ``show_rules``, the
    rule that resolved it); ``notes`` and ``readings`` as in draw_pag."""
    pos = layout(names, outcome)
    ends = []
    for e in dag:
        pa, pb = pos[e["source"]], pos[e["target"]]
        u = (pb - pa) / np.linalg.norm(pb - pa)
        ends.append((pa + NODE_R * u, pb - NODE_R * u))
    placed: list[np.ndarray] = []
    for i, (e, (a_end, b_end)) in enumerate(zip(dag, ends, strict=True)):
        ax.annotate("", xy=b_end, xytext=a_end,
                    arrowprops={"arrowstyle": "-|>,head_length=0.6,head_width=0.3", "color": "#222222",
                                "lw": 1.2 + 2.0 * min(abs(e["strength"]), 2.0) / 2.0}, zorder=1)
        spot = label_spot(a_end, b_end, [s for j, s in enumerate(ends) if j != i], list(pos.values()), placed,
                          offset=0.09 if show_rules else 0.07)
        placed.append(spot)
        label = f"{e['strength']:+.2f}".replace("-", "−")
        label += f"\n{SHORT_RULES.get(e['rule'], e['rule'])}" if show_rules else ""
        ax.text(spot[0], spot[1], label, fontsize=7.5 if show_rules else 9, ha="center", va="center",
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "#bbbbbb", "alpha": 0.95}, zorder=2)
    for n, p in pos.items():
        _node(ax, p, n, colors.get(n, "#444444"))
    _notes(ax, pos, notes)
    _readings(ax, pos, readings, colors)
    _finish(ax, title, wide=bool(readings), reach=max(abs(float(p[0])) for p in pos.values()))


def _readings(ax, pos: dict[str, np.ndarray], readings: dict[str, str] | None,
              colors: dict[str, str]) -> None:
    """Each factor's reading beside its node, on the side away from the arc's centre,
    where no edge runs (edges go inwards, to the outcome and the other factors)."""
    centre = np.array([0.0, 0.35 if len(pos) <= 5 else 0.1])  # the arc's centre, as layout() has it
    size = 8.5 if len(pos) <= 5 else 7.0  # more factors sit closer on the arc
    for n, text in (readings or {}).items():
        if n not in pos:
            continue
        d = pos[n] - centre
        d = d / (np.linalg.norm(d) or 1.0)
        spot = pos[n] + (NODE_R + 0.03) * d
        ha = "right" if d[0] < -0.35 else "left" if d[0] > 0.35 else "center"
        va = "bottom" if d[1] > 0.35 else "top" if d[1] < -0.35 else "center"
        ax.text(spot[0], spot[1], text.replace(", ", ",\n"), ha=ha, va=va, fontsize=size,
                color=colors.get(n, "#222222"), fontweight="bold", linespacing=1.1, zorder=4)


def _notes(ax, pos: dict[str, np.ndarray], notes: dict[str, str] | None) -> None:
    """Why a factor has no edge, as footnotes under the graph: written beside a node they
    ran over edges and edge labels."""
    lines = [f"{n}: {' '.join(text.split())}" for n, text in (notes or {}).items() if n in pos]
    if lines:
        # under the PAG's legend of marks (at y = -0.78), inside the limits _finish sets
        ax.text(0.0, -0.84, "\n".join(lines), ha="center", va="top", fontsize=7, color="#333333",
                style="italic", clip_on=False)


def _finish(ax, title: str, wide: bool = False, reach: float = 1.0) -> None:
    """Limits (``wide``: room for the readings beside the nodes; ``reach``: the farthest
    node from the centre line), no axes, the title."""
    half = reach + (0.6 if wide else 0.25)
    ax.set_xlim(-half, half)
    ax.set_ylim(-0.85, 1.2 if wide else 1.05)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title, fontsize=11)


def draw_trajectory(ax, positions: np.ndarray, labels: np.ndarray, names: list[str],
                    descriptions: dict[str, str]) -> None:
    """Ego trajectory (x vs y) coloured by TSCF; TSCFs labelled in temporal order."""
    xy = positions[1:]
    for i, name in enumerate(names):
        m = labels == i
        if m.any():
            ax.scatter(xy[m, 0], xy[m, 1], s=14, color=TSCF_COLORS[i % len(TSCF_COLORS)],
                       label=f"{name}: {descriptions.get(name, '')}", zorder=2)
    ax.plot(xy[:, 0], xy[:, 1], color="#999999", lw=0.8, zorder=1)
    seen = []
    for t, lab in enumerate(labels):
        if lab not in seen:
            seen.append(lab)
            ax.annotate(names[lab], xy[t], xytext=(0, 12), textcoords="offset points", ha="center", fontsize=10,
                        fontweight="bold", color=TSCF_COLORS[lab % len(TSCF_COLORS)])
    for y in (-2, 2, 6):
        ax.axhline(y, color="#cccccc", lw=1, ls="--" if y == 2 else "-", zorder=0)
    ax.set_xlabel("x (m, along the road)")
    ax.set_ylabel("y (m); left lane at 0, ego lane at 4")
    ax.invert_yaxis()
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.2)
