"""Figures and a written reading of the overtaking study (paper Figures 3 and 4)."""

from __future__ import annotations

import collections
import json
from pathlib import Path

import numpy as np

from erci.explain.figures import TSCF_COLORS, draw_dag, draw_pag, draw_trajectory
from erci.explain.overtaking import Instance, analyse


def describe(actions: np.ndarray, dy: np.ndarray) -> str:
    """A reading of a TSCF from its mean acceleration and mean lateral motion per step."""
    acc = float(actions[:, 0].mean())
    lateral = float(dy.mean())
    lat = "move left" if lateral < -0.15 else "move right" if lateral > 0.15 else "keep lane"
    lon = "accelerate" if acc > 0.15 else "brake" if acc < -0.15 else "hold speed"
    return f"{lat}, {lon}"


def explanation(record: dict, desc: dict[str, str], phases: dict[str, str], kinds: collections.Counter) -> str:
    tau = record["tscf_strength"]
    lines = ["# The overtaking study: what the causal module found", "",
             f"{record['n_episodes']} instances ({', '.join(f'{v} {k}' for k, v in kinds.most_common())}); "
             f"{record['segments_per_episode']:.1f} segments per instance.", "",
             "| TSCF | reading of its actions | controller phase it mostly covers | present in | tau(F -> R) |",
             "|---|---|---|---|---|"]
    for t in record["tscfs"]:
        lines.append(f"| {t['name']} | {desc[t['name']]} | {phases[t['name']]} | {t['presence_rate']:.0%} | "
                     f"{tau[t['name']]:+.3f} |")
    lines.append("")
    nz = {k: v for k, v in tau.items() if v}
    paths = record.get("paths", {})
    if nz:
        up = max(nz, key=lambda k: nz[k])
        down = min(nz, key=lambda k: nz[k])
        for name, verb in ((up, "raises"), (down, "lowers")):
            if (verb == "raises" and nz[name] > 0) or (verb == "lowers" and nz[name] < 0):
                via = "; ".join(" -> ".join(p["path"]) + f" ({p['strength']:+.3f})" for p in paths.get(name, []))
                direct = any(len(p["path"]) == 2 for p in paths.get(name, []))
                lines.append(f"- **{name}** ({desc[name]}) {verb} the outcome most: tau = {nz[name]:+.3f}, "
                             f"{'directly' if direct else 'only through other factors'} (paths: {via}).")
    none = [k for k, v in tau.items() if not v]
    if none:
        lines.append(f"- No directed path to the outcome: {', '.join(none)} (their transitions keep the mean weight; "
                     "a factor present in every instance carries no information, as the paper's F1).")
    for lat in record.get("latent", []):
        lines.append(f"- `{lat}`: a hidden common cause of its two ends (no directed path between them); "
                     "it carries no strength.")
    for n in record.get("notes", []):
        lines.append(f"- Temporal order: {n}.")
    return "\n".join(lines) + "\n"


def write_study(inst: list[Instance], out: Path, seed: int = 0) -> dict:
    """Run the causal module on the instances and write every figure and the explanation.

    Returns the analysis record; raises RuntimeError if the analysis fell back.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = collections.Counter(i.kind for i in inst)
    a = analyse(inst, seed=seed)
    if not a.ok:
        raise RuntimeError(f"the causal analysis fell back: {a.record['fallback']}")
    rec = a.record
    names = [t["name"] for t in rec["tscfs"]]
    labels = a.tscfs.labels
    desc, phases = {}, {}
    for i, name in enumerate(names):
        acts = np.concatenate([inst[e].actions[labels[e] == i] for e in range(len(inst))])
        dy = np.concatenate([np.diff(inst[e].positions[:, 1])[labels[e] == i] for e in range(len(inst))])
        desc[name] = describe(acts, dy)
        ph = collections.Counter(p for e in range(len(inst)) for p, lab in zip(inst[e].phases, labels[e], strict=True)
                                 if lab == i)
        top, cnt = ph.most_common(1)[0]
        phases[name] = f"{top.replace('_', ' ')} ({cnt / sum(ph.values()):.0%})"
    out.mkdir(parents=True, exist_ok=True)

    # (a) a representative clean overtake: the one showing the most TSCFs, fewest segments
    cands = [e for e in range(len(inst)) if inst[e].kind == "overtake"] or list(range(len(inst)))
    best = max(cands, key=lambda e: (len(set(labels[e].tolist())), -int(np.count_nonzero(np.diff(labels[e])))))
    fig, ax = plt.subplots(figsize=(11, 3.8))
    draw_trajectory(ax, inst[best].positions, labels[best], names, desc)
    ax.set_title(f"(a) instance {best}: ego trajectory coloured by TSCF (outcome {inst[best].outcome:+.2f})")
    fig.tight_layout()
    _save(fig, out, "figure4a_trajectory")

    # the readings go into analysis.json, so Figures 3 and 4b can be redrawn from it alone
    rec = {**rec, "readings": desc}
    draw_graphs(rec, out)

    text = explanation(rec, desc, phases, kinds)
    (out / "explanation.md").write_text(text)
    (out / "analysis.json").write_text(json.dumps(rec, indent=1))
    return rec


def graph_nodes(rec: dict, outcome: str = "R") -> tuple[list[str], dict[str, str]]:
    """The nodes Figures 3/4b draw and a note for each factor left out of the graph.
    Every TSCF is drawn, also one present in every (or no) instance that the analysis left
    out: the factor with no relationship to the outcome is the paper's point."""
    names = [t["name"] for t in rec["tscfs"]]
    notes = {n: ("in every instance:\nno information, no edge" if t["presence_rate"] >= 1 else "no edge")
             for n, t in zip(names, rec["tscfs"], strict=True) if n not in rec["variables"]}
    return names + [outcome], notes


def draw_graphs(rec: dict, out: Path, readings: dict[str, str] | None = None) -> None:
    """Figures 4b (PAG beside the resolved DAG with strengths) and 3 (the resolution rules)
    from an analysis record; usable on a saved ``analysis.json`` without rerunning anything.
    Each TSCF is named by its reading (describe(): what its actions do), from ``readings``
    or the record's own "readings" (write_study saves them there); without either the
    nodes carry their names only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    variables, notes = graph_nodes(rec)
    readings = readings if readings is not None else rec.get("readings")
    colors = {n: TSCF_COLORS[i % len(TSCF_COLORS)] for i, n in enumerate(variables[:-1])}
    colors["R"] = "#333333"
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    draw_pag(axes[0], rec["pag"], variables, "R", "(b) PAG (GFCI) over the TSCFs and the outcome R", colors,
             notes, readings)
    draw_dag(axes[1], rec["dag"], variables, "R", "resolved DAG with edge strengths (direct effects)", colors,
             notes=notes, readings=readings)
    fig.tight_layout()
    _save(fig, out, "figure4b_pag_dag")

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    draw_pag(axes[0], rec["pag"], variables, "R", "PAG with uncertain edges (o->, o-o, <->)", colors, notes,
             readings)
    draw_dag(axes[1], rec["dag"], variables, "R", "DAG after the resolution rules (rule per edge)", colors,
             show_rules=True, notes=notes, readings=readings)
    fig.tight_layout()
    _save(fig, out, "figure3_resolution")


def _save(fig, out: Path, name: str) -> None:
    from erci.analysis.plots import save_figure

    save_figure(fig, out, name, dpi=130)


