"""Figures from the runs on disk: learning curves, Table 2/3 bars, an aggregate plot.

    python -m erci.analysis.plots --runs results/raw/quick --tables results/tables/quick \
        --out results/figures/quick

Every figure draws a model in one colour and line style and names it as the tables do
(erci.analysis.runs.model_name: DDPG, TD3-ERCI, TD3-ERCI-placebo, ...). Besides the
paper's eight models it draws the controls ERCI is set against where they have runs: the
placebo (``<algo>-erci_placebo``, in the runs' own tree) and the flat control
(``<algo>-erci_flat``), whose runs live outside the protocol's tree, in
``<root>/controls/raw/<profile>`` beside ``<root>/raw/<profile>`` (``--controls``). The
controls are never part of Tables 1-3, only of the curves and the aggregate.

Writes PNG and PDF of:

- ``curves_<env>`` (text width; DDPG above TD3) and ``curves_all`` (algorithms in rows,
  environments in columns): the 10-episode moving average of the return that BS/SAS use,
  mean over seeds with a band that says what it is (the range over seeds below 5 seeds,
  else a 95 % bootstrap CI of the mean). Each algorithm has two panels: the whole run, and
  the run after its first fifth with the y-axis fitted to it, since the random warm-up
  spans most of the whole run's y-range and flattens the plateau over which AS is decided.
- ``improvements`` (Tables 2 and 3: ours with their seed interval, the paper's changes
  recomputed from its own Table 1, its printed values marked where they fall outside
  what Table 1's integer rounding allows). Each panel's axis shows every bar and zero and
  the whiskers out to twice the bars' span; a whisker reaching beyond is cut at the axis,
  marked with a triangle and its end written beside it.
- ``aggregate``: the IQM of normalised AS with stratified-bootstrap intervals (the rliable
  protocol; rliable itself does not import beside pandas 3, through its dependency arch),
  over all environments and per environment. Normalised AS is the verdict's
  (erci.analysis.verdict): (AS - random) / (best - random) per environment, random = the
  mean return of its runs' random-action warm-up episodes, best = its best run's AS; the
  figure states both numbers per environment.

Files are written without timestamps, so rebuilding from the same runs leaves them byte
for byte the same.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import font_manager
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from erci.analysis.metrics import METRICS, moving_average
from erci.analysis.runs import (
    CONTROL_NAMES,
    ENVS,
    MODEL_NAMES,
    add_envs_option,
    find_runs,
    load_episodes,
    model_name,
    no_runs_error,
    of_envs,
    parse_run_dir,
    warn_absent_envs,
)
from erci.analysis.scores import load_runs, normalise
from erci.analysis.stats import LEVEL, stratified_iqm
from erci.analysis.tables import (
    MIN_SEEDS_CI,
    PAIRS_T2,
    PAIRS_T3,
    PAPER_T2,
    PAPER_T3,
    load_paper_table1,
    relative_changes,
)
from erci.run.memo import memoising

ALGOS = {"ddpg": "DDPG", "td3": "TD3"}
# The replay variants in drawing order: the paper's four, then the controls. One colour
# per variant (Okabe-Ito, distinguishable in colour-blind vision), one line style each
# (the controls dotted / dash-dotted, so they stay apart from ERCI in greyscale too);
# algorithms get separate panels. Every figure of erci.analysis draws with these.
VARIANTS = ("uniform", "per", "erci", "perci", "erci_placebo", "erci_flat", "perci_placebo", "perci_flat")
VARIANT_COLORS = {"uniform": "#000000", "per": "#0072B2", "erci": "#D55E00", "perci": "#009E73",
                  "erci_placebo": "#CC79A7", "erci_flat": "#E69F00", "perci_placebo": "#56B4E9",
                  "perci_flat": "#999999"}
VARIANT_STYLES = {"uniform": "-", "per": "-", "erci": "--", "perci": "--", "erci_placebo": ":",
                  "erci_flat": "-.", "perci_placebo": ":", "perci_flat": "-."}
assert set(VARIANTS) == {b for _, b in (*MODEL_NAMES, *CONTROL_NAMES)}
# display name -> (algo, buffer), for the models and their controls
MODEL_KEYS = {model_name(a, b): (a, b) for a in ALGOS for b in VARIANTS}
COLORS = {m: VARIANT_COLORS[b] for m, (_, b) in MODEL_KEYS.items()}
STYLES = {m: VARIANT_STYLES[b] for m, (_, b) in MODEL_KEYS.items()}
CONTROL_VARIANTS = tuple(b for b in VARIANTS if any(b == c for _, c in CONTROL_NAMES))
# The aggregate's order: each algorithm's baseline, ERCI beside its controls, then PER and PERCI
GROUPED = ("uniform", "erci", "erci_placebo", "erci_flat", "per", "perci", "perci_placebo", "perci_flat")
# Paper widths in inches (a two-column paper: one column, the full text width).
COLUMN_W, TEXT_W = 3.4, 7.0
# Printed-value check: Table 1 is printed in integers, so each recomputed change may move by
# what rounding every entry by up to 0.5 allows; a printed value outside that is marked.
ROUNDING = 0.5
# A whisker end further from the bars than this many times their span (zero included) is
# cut at the axis and its value written beside it.
WHISKER_REACH = 2.0


def bundled_fonts_only() -> None:
    """Draw with matplotlib's own DejaVu fonts, never a system copy of the same family, so
    that a figure's bytes do not depend on the machine: a system DejaVu Sans (Debian's
    fonts-dejavu) numbers its glyphs otherwise, and a PDF names its font subsets by a hash
    of the glyph numbers, so the same figure's PDF differed between machines with and
    without the package (its PNG did not)."""
    data = Path(matplotlib.get_data_path()).resolve()
    fm = font_manager.fontManager
    system = [f for f in fm.ttflist if f.name.startswith("DejaVu") and not Path(f.fname).resolve().is_relative_to(data)]
    if not system:
        return
    # the font list may not hold matplotlib's copies at all when a system copy is installed
    fm.ttflist = [f for f in fm.ttflist if f not in system]
    for path in sorted((data / "fonts" / "ttf").glob("DejaVu*.ttf")):
        fm.addfont(str(path))  # also drops every cached lookup


def _save(fig, out: Path, name: str) -> None:
    """PNG + PDF, byte-identical when nothing changed (no creation date in the PDF)."""
    save_figure(fig, out, name)


def save_figure(fig, out: Path, name: str, dpi: int = 200) -> None:
    """Write ``name``.png and .pdf deterministically: no timestamp and matplotlib's own
    fonts, so rebuilding a figure from the same data leaves a tracked file unmodified."""
    bundled_fonts_only()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{name}.png", dpi=dpi, bbox_inches="tight", metadata={"Software": None})
    fig.savefig(out / f"{name}.pdf", bbox_inches="tight", metadata={"CreationDate": None, "Producer": None,
                                                                      "Creator": None})
    plt.close(fig)


def env_title(env: str) -> str:
    """An environment's name as the tables print it (Highway, Reacher, ...)."""
    return env.capitalize()


def plateau_from(n_episodes: int) -> int:
    """The first episode of a learning curve's plateau panel: the run after its first fifth
    (episode 200 of 1000), which leaves out the random warm-up and the steepest rise."""
    return n_episodes // 5


def default_controls(runs: Path) -> Path | None:
    """Where the controls of the runs under ``runs`` live by the reference's layout:
    ``<root>/controls/raw/<profile>[/<env>]`` for ``<root>/raw/<profile>[/<env>]``; None
    when ``runs`` has no ``raw`` part or that directory does not exist."""
    parts = Path(runs).parts
    raw = max((i for i, part in enumerate(parts) if part == "raw"), default=None)
    if raw is None:
        return None
    path = Path(*parts[:raw], "controls", *parts[raw:])
    return path if path.is_dir() else None


def load_curves(root: Path, window: int, envs: list[str] | None = None,
                controls: Path | None = None) -> dict[tuple[str, str], list[np.ndarray]]:
    """(env, model display name) -> the moving-average return curve of every run (of
    ``envs``, default all) under ``root``, the paper's models and their controls alike, and
    of the control runs under ``controls``; a control under both roots is taken from
    ``root`` (its runs are not counted twice)."""
    curves: dict[tuple[str, str], list[np.ndarray]] = {}
    from_controls: dict[tuple[str, str], list[np.ndarray]] = {}
    for base, into in ((root, curves), (controls, from_controls)):
        if base is None:
            continue
        for run_dir in find_runs(base, envs):
            ids = parse_run_dir(run_dir)
            if into is from_controls and (str(ids["algo"]), str(ids["buffer"])) not in CONTROL_NAMES:
                continue  # a controls tree adds controls only, never another model's runs
            df = load_episodes(run_dir)
            if len(df) == 0:
                continue
            model = model_name(str(ids["algo"]), str(ids["buffer"]))
            into.setdefault((str(ids["env"]), model), []).append(moving_average(df["return"].to_numpy(), window))
    for key, runs in from_controls.items():
        if key in curves:
            print(f"warning: {key[1]} {key[0]} has runs under {root} and {controls}; those under {root} are drawn",
                  file=sys.stderr)
        else:
            curves[key] = runs
    return curves


def band(arr: np.ndarray, rng: np.random.Generator, n_boot: int = 1000) -> tuple[np.ndarray, np.ndarray, str]:
    """The band around the mean curve of ``arr`` (runs x episodes) and what it is: with
    fewer than MIN_SEEDS_CI runs the range over runs (a bootstrap "CI" would only restate
    it), else the 95 % bootstrap CI of the mean."""
    n = arr.shape[0]
    if n < MIN_SEEDS_CI:
        return arr.min(0), arr.max(0), f"range over {n} seeds"
    idx = rng.integers(0, n, size=(n_boot, n))
    means = arr[idx].mean(1)
    return np.percentile(means, 2.5, axis=0), np.percentile(means, 97.5, axis=0), "95 % bootstrap CI of the mean"


def _panel_models(curves: dict, env: str, algo: str) -> list[str]:
    """The models of ``algo`` with runs in ``env``, in drawing order."""
    return [model_name(algo, b) for b in VARIANTS if (env, model_name(algo, b)) in curves]


def _n_episodes(curves: dict, env: str, algo: str, window: int) -> int:
    """The episodes of the longest run of ``algo`` in ``env`` (its curve is shorter by the window)."""
    return max(len(r) for m in _panel_models(curves, env, algo) for r in curves[(env, m)]) + window - 1


def _draw_pair(whole, tail, curves: dict, env: str, algo: str, window: int,
               rng: np.random.Generator) -> set[str]:
    """One algorithm in one environment: every model's curve over the whole run in
    ``whole`` and, in ``tail``, its moving averages whose window lies after plateau_from()
    (y fitted to the mean curves there,
    bands may run off it; a vertical line in ``whole`` marks where ``tail`` starts);
    returns the band kinds drawn."""
    kinds: set[str] = set()
    n_eps = _n_episodes(curves, env, algo, window)
    start = plateau_from(n_eps)
    y_lo, y_hi = np.inf, -np.inf
    for model in _panel_models(curves, env, algo):
        runs = curves[(env, model)]
        n = min(len(r) for r in runs)
        arr = np.stack([r[:n] for r in runs])
        x = np.arange(window, window + n)  # MA_t sits at the episode ending its window
        mean = arr.mean(0)
        lo = hi = mean
        if len(runs) > 1:
            lo, hi, kind = band(arr, rng)
            kinds.add(kind)
        keep = x - window + 1 >= start  # moving averages over episodes of the tail only
        for ax, sel in ((whole, slice(None)), (tail, keep)):
            ax.plot(x[sel], mean[sel], STYLES[model], color=COLORS[model], lw=1.0, label=model, zorder=2)
            if len(runs) > 1:
                ax.fill_between(x[sel], lo[sel], hi[sel], color=COLORS[model], alpha=0.12, lw=0, zorder=1)
        if keep.any():  # fitted to the means: a band's dip would again flatten the lines
            y_lo, y_hi = min(y_lo, float(mean[keep].min())), max(y_hi, float(mean[keep].max()))
    if np.isfinite(y_lo) and y_hi > y_lo:
        pad = 0.05 * (y_hi - y_lo)
        tail.set_ylim(y_lo - pad, y_hi + pad)
    tail.set_xlim(start, n_eps)
    whole.axvline(start, color="#888888", lw=0.7, ls=(0, (1, 2)), zorder=0.5)
    for ax in (whole, tail):
        ax.grid(alpha=0.3, lw=0.5)
        ax.tick_params(labelsize=6.5)
    whole.set_title(f"{ALGOS[algo]}, whole run", fontsize=7)
    tail.set_title(f"{ALGOS[algo]}, episodes {start}–{n_eps}, zoomed", fontsize=7)
    return kinds


def _band_title(kinds: set[str]) -> str:
    return ("mean over seeds; band: " + (", ".join(sorted(kinds)) if kinds else "none (one seed)")
            + ";\nzoomed: the moving averages over episodes after the run's first fifth (the dotted line), "
              "the y-axis fitted to the mean curves")


def _title_over(fig, axes: np.ndarray, text: str) -> None:
    """A line of text centred over the grid of ``axes`` (after tight_layout), not over the
    figure, which the legends right of it widen."""
    boxes = [ax.get_position() for ax in axes.ravel() if ax.get_visible()]
    x = (min(b.x0 for b in boxes) + max(b.x1 for b in boxes)) / 2
    fig.text(x, max(b.y1 for b in boxes) + 0.06, text, ha="center", va="bottom", fontsize=7)


def _row_legend(ax, models: list[str], only: dict[str, list[str]], y: float = 0.5) -> None:
    """A legend right of ``ax`` (the last panel of one algorithm's row), centred at height
    ``y`` in its axes coordinates; a model drawn in some environments only says in which."""
    handles = [Line2D([], [], color=COLORS[m], ls=STYLES[m], lw=1.3,
                      label=m + (f" ({', '.join(env_title(e) for e in only[m])} only)" if m in only else ""))
               for m in models]
    ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.03, y), fontsize=6.5,
              frameon=False, handlelength=2.6)


def plot_curves(curves: dict, out: Path, window: int) -> None:
    """curves_<env> (the whole run beside the plateau, DDPG above TD3) and curves_all
    (environments in columns, each algorithm's whole run above its plateau)."""
    envs = [e for e in ENVS if any(k[0] == e for k in curves)]
    algos = [a for a in ALGOS if any(MODEL_KEYS[m][0] == a for _, m in curves)]
    for env in envs:
        rng = np.random.default_rng(0)
        env_algos = [a for a in algos if _panel_models(curves, env, a)]
        fig, axes = plt.subplots(len(env_algos), 2, figsize=(TEXT_W, 1.9 * len(env_algos) + 0.4), squeeze=False,
                                 gridspec_kw={"width_ratios": [1, 1.25]})
        kinds: set[str] = set()
        for i, algo in enumerate(env_algos):
            kinds |= _draw_pair(axes[i, 0], axes[i, 1], curves, env, algo, window, rng)
            axes[i, 0].set_ylabel(f"return, MA({window})", fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel("episode", fontsize=7)
        fig.tight_layout(h_pad=0.8, w_pad=0.8, rect=(0, 0, 1, 0.95))
        _title_over(fig, axes, f"{env_title(env)}: {_band_title(kinds)}")
        for i, algo in enumerate(env_algos):
            _row_legend(axes[i, 1], _panel_models(curves, env, algo), {})
        _save(fig, out, f"curves_{env}")
    rng = np.random.default_rng(0)
    fig, axes = plt.subplots(2 * len(algos), len(envs), figsize=(TEXT_W, 1.55 * 2 * len(algos) + 0.4),
                             squeeze=False)
    kinds = set()
    for j, env in enumerate(envs):
        for i, algo in enumerate(algos):
            whole, tail = axes[2 * i, j], axes[2 * i + 1, j]
            if not _panel_models(curves, env, algo):
                whole.set_visible(False)
                tail.set_visible(False)
                continue
            kinds |= _draw_pair(whole, tail, curves, env, algo, window, rng)
            # shorter titles than curves_<env>'s: up to five panels share the text width
            tail.set_title(f"{ALGOS[algo]} from ep. {plateau_from(_n_episodes(curves, env, algo, window))}, zoomed",
                           fontsize=6.5)
            if i == 0:
                whole.set_title(f"{env_title(env)}\n{whole.get_title()}", fontsize=7)
            if j == 0:
                whole.set_ylabel(f"return, MA({window})", fontsize=7)
                tail.set_ylabel(f"return, MA({window})", fontsize=7)
        axes[-1, j].set_xlabel("episode", fontsize=7)
    fig.tight_layout(h_pad=0.5, w_pad=0.5, rect=(0, 0, 1, 0.97))
    _title_over(fig, axes, _band_title(kinds))
    for i, algo in enumerate(algos):
        models = [model_name(algo, b) for b in VARIANTS if any(m == model_name(algo, b) for _, m in curves)]
        have = {m: [e for e in envs if (e, m) in curves] for m in models}
        only = {m: es for m, es in have.items() if len(es) < len(envs)}
        _row_legend(axes[2 * i, -1], models, only, y=-0.2)
    _save(fig, out, "curves_all")


def paper_changes(envs: list[str] | None = None) -> pd.DataFrame:
    """The paper's Tables 2/3 recomputed from its own Table 1 (over ``envs``, default all
    five), with the interval its integer rounding allows, beside its printed values: model,
    metric, recomputed, rounding_lo, rounding_hi, printed, disagrees. The printed values
    average all five environments, so ``disagrees`` is only set when ``envs`` is all five."""
    envs = list(envs) if envs else list(ENVS)
    t1 = load_paper_table1()
    t1 = t1[t1["env"].isin(envs)]
    val = t1.set_index(["model", "env", "metric"])["value"]
    rows = []
    for pairs, printed in ((PAIRS_T2, PAPER_T2), (PAIRS_T3, PAPER_T3)):
        rec = relative_changes(t1, pairs).set_index("model")
        for base, new in pairs:
            for m in METRICS:
                los, his = [], []
                for env in envs:
                    b, n = val[(base, env, m)], val[(new, env, m)]
                    corners = [100.0 * (nn - bb) / abs(bb) for bb in (b - ROUNDING, b + ROUNDING)
                               for nn in (n - ROUNDING, n + ROUNDING)]
                    los.append(min(corners))
                    his.append(max(corners))
                rows.append({"model": new, "metric": m, "recomputed": float(rec.loc[new, m]),
                             "rounding_lo": float(np.mean(los)), "rounding_hi": float(np.mean(his)),
                             "printed": printed[new][m]})
    d = pd.DataFrame(rows)
    d["disagrees"] = ((d["printed"] < d["rounding_lo"]) | (d["printed"] > d["rounding_hi"])) \
        & (set(envs) == set(ENVS))
    return d


def covered_envs(tables: Path) -> list[str]:
    """The environments with at least one value in a built Table 1 (table1_long.csv), in
    the paper's order; all five when the file is absent (a table built from a Table 1)."""
    path = tables / "table1_long.csv"
    if not path.exists():
        return list(ENVS)
    long = pd.read_csv(path)
    have = set(long.loc[long["value"].notna(), "env"])
    return [e for e in ENVS if e in have] or list(ENVS)


def robust_limits(points: np.ndarray, ends: np.ndarray, reach: float = WHISKER_REACH) -> tuple[float, float]:
    """The value range a bar panel shows: every point (bar) and zero, and the whisker
    ``ends`` as far as ``reach`` times the points' span beyond them. One whisker of a
    resample that exploded (a 1200 % SAS end) would otherwise flatten every bar; the
    caller marks the ends outside this range."""
    p = np.asarray(points, float)
    p = np.append(p[np.isfinite(p)], 0.0)
    e = np.asarray(ends, float)
    e = e[np.isfinite(e)]
    lo0, hi0 = float(p.min()), float(p.max())
    span = (hi0 - lo0) or 1.0
    lo = max(min([lo0, *e.tolist()]), lo0 - reach * span)
    hi = min(max([hi0, *e.tolist()]), hi0 + reach * span)
    return lo, hi


def plot_improvements(tables: Path, out: Path) -> None:
    """Tables 2/3 as bars: ours with their seed interval, the paper's recomputed from its
    Table 1, and its printed value marked where it disagrees with that recomputation; each
    panel's axis is robust_limits(), a whisker cut there is marked and its end written."""
    frames = []
    for name in ("table2", "table3"):
        path = tables / f"{name}.csv"
        if not path.exists():
            print(f"warning: {path} missing; run `make tables` first", file=sys.stderr)
            return
        df = pd.read_csv(path)
        for _, r in df.iterrows():
            for m in METRICS:
                frames.append({"model": r["model"], "metric": m, "ours": r[m],
                               "lo": r.get(f"{m}_lo", np.nan), "hi": r.get(f"{m}_hi", np.nan),
                               "interval": r.get(f"{m}_interval", ""), "n": r.get(f"{m}_n_seeds_min", np.nan)})
    envs = covered_envs(tables)
    d = pd.DataFrame(frames).merge(paper_changes(envs), on=["model", "metric"])
    models = list(dict.fromkeys(d["model"]))
    paper_label = ("paper (from its Table 1)" if len(envs) == len(ENVS)
                   else f"paper (from its Table 1, same {len(envs)} env{'s' if len(envs) > 1 else ''}: "
                        f"{', '.join(env_title(e) for e in envs)})")
    fig, axes = plt.subplots(1, 4, figsize=(TEXT_W, 2.5), sharey=False)
    x = np.arange(len(models))
    clipped_any = False
    for ax, m in zip(axes, METRICS, strict=True):
        sub = d[d["metric"] == m].set_index("model").loc[models]
        colors = [COLORS[k] for k in models]
        ours, lo_end, hi_end = (sub[c].to_numpy(float) for c in ("ours", "lo", "hi"))
        shown = [ours, sub["recomputed"].to_numpy(float)]
        bad = sub["disagrees"].to_numpy()
        if bad.any():
            shown.append(sub["printed"].to_numpy(float)[bad])
        y_lo, y_hi = robust_limits(np.concatenate(shown), np.concatenate([lo_end, hi_end]))
        ax.bar(x - 0.2, ours, 0.4, color=colors, label="ours")
        if np.isfinite(lo_end).any() or np.isfinite(hi_end).any():
            lo_c, hi_c = np.clip(lo_end, y_lo, y_hi), np.clip(hi_end, y_lo, y_hi)
            err = np.array([ours - lo_c, hi_c - ours])
            ax.errorbar(x - 0.2, ours, yerr=np.where(np.isfinite(err), err, 0), fmt="none",
                        ecolor="#444444", elinewidth=0.8, capsize=2)
            for end, edge, marker, va in ((hi_end, y_hi, "^", "top"), (lo_end, y_lo, "v", "bottom")):
                cut = np.isfinite(end) & ((end > y_hi) if marker == "^" else (end < y_lo))
                for k in np.flatnonzero(cut):
                    clipped_any = True
                    ax.plot(x[k] - 0.2, edge, marker, color="#444444", ms=4, clip_on=False, zorder=5)
                    ax.annotate(f"{end[k]:+.0f}".replace("-", "−"), (x[k] - 0.2, edge), xytext=(4, 0),
                                textcoords="offset points", fontsize=6, va=va, ha="left", color="#444444")
        ax.bar(x + 0.2, sub["recomputed"], 0.4, color="white", edgecolor=colors, hatch="////", lw=0.8,
               label=paper_label)
        if bad.any():
            ax.scatter((x + 0.2)[bad], sub["printed"].to_numpy()[bad], marker="x", color="black", s=22, lw=1.2,
                       zorder=4, label="paper, printed (disagrees)")
        pad = 0.06 * (y_hi - y_lo)
        ax.set_ylim(y_lo - pad, y_hi + pad)
        ax.axhline(0, color="black", lw=0.6)
        ax.set_xticks(x, [k.replace("-", "-\n", 1) for k in models], fontsize=6.5)
        ax.set_title(f"{m} change (%)" + (", lower better" if m == "SAS" else ""), fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(axis="y", alpha=0.3, lw=0.5)
    kinds = {str(k) for k in d["interval"] if isinstance(k, str) and k}
    n = d["n"].dropna()
    whisk = ("whiskers: " + "; ".join(sorted(kinds)) + (f", n = {int(n.min())} seeds per cell" if len(n) else "")
             if kinds else "no seed interval (built from a Table 1)")
    handles = [Patch(facecolor="#888888", label="ours"),
               Patch(facecolor="white", edgecolor="#555555", hatch="////", label=paper_label)]
    if len(envs) == len(ENVS):
        handles.append(Line2D([], [], marker="x", color="black", ls="none", label="paper, printed, where it disagrees"))
    if clipped_any:
        handles.append(Line2D([], [], marker="^", color="#444444", ls="none", ms=4,
                              label="whisker cut at the axis (its end written beside it)"))
    labels = [h.get_label() for h in handles]
    fig.tight_layout()
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.98), ncol=min(len(handles), 4),
               fontsize=7, frameon=False, title=f"Tables 2-3, mean over environments{ids_as_run(tables, envs)}; "
                                                f"{whisk}", title_fontsize=7)
    _save(fig, out, "improvements")


def ids_as_run(tables: Path, envs: list[str]) -> str:
    """" (as run: highway-fast-v0, ...)": the environment ids our runs trained on, from the
    tables' runs.csv, so that the figure says Highway ran as highway-fast-v0, as the tables'
    notes do; empty where the runs record no id."""
    path = tables / "runs.csv"
    if not path.exists():
        return ""
    runs = pd.read_csv(path)
    if "env_id" not in runs:
        return ""
    ids = [", ".join(sorted(runs.loc[runs["env"] == e, "env_id"].dropna().unique())) for e in envs]
    return f" (as run: {', '.join(i for i in ids if i)})" if any(ids) else ""


def normalised_runs(runs_root: Path, envs: list[str] | None = None, controls: Path | None = None,
                    window: int = 10) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The finished runs under ``runs_root`` (of ``envs``) and the control runs under
    ``controls``, each with its model's display name and normalised AS (column ``norm``),
    and the normalisation per environment (env, random, random_source, best). The
    normalisation is the verdict's, from ``runs_root``'s runs alone, so the IQMs equal
    erci.analysis.verdict's; a control run is scaled by the same numbers."""
    runs, norms = load_runs(runs_root, window, envs)
    if runs.empty:
        return runs, norms
    if controls is not None:
        extra, _ = load_runs(controls, window, envs)
        if not extra.empty:
            key = ["env", "arm"]
            known = set(map(tuple, runs[key].to_numpy()))
            is_control = extra["arm"].map(lambda a: tuple(a.split("-", 1)) in CONTROL_NAMES)
            fresh = extra[is_control & ~extra[key].apply(tuple, axis=1).isin(known)]
            fresh = fresh[fresh["env"].isin(norms["env"])]
            runs = pd.concat([runs, fresh], ignore_index=True)
    runs["model"] = [model_name(*a.split("-", 1)) for a in runs["arm"]]
    runs["norm"] = normalise(runs, norms)
    return runs, norms


def aggregate_iqms(runs: pd.DataFrame, reps: int = 10_000, seed: int = 0) -> pd.DataFrame:
    """IQM of normalised AS per scope and model with its stratified-bootstrap interval
    (erci.analysis.verdict.stratified_iqm): scope 'all' (when there are several
    environments; a model counts there only with runs in every one) and each environment.
    ``runs`` as normalised_runs() gives them. One row per (scope, model) with its envs,
    fewest seeds per environment, iqm, lo, hi; NaN where the model has no runs in some
    environment of the scope."""
    envs = [e for e in ENVS if e in set(runs["env"])]
    scopes = ([("all", envs)] if len(envs) > 1 else []) + [(e, [e]) for e in envs]
    models = [model_name(a, b) for a in ALGOS for b in GROUPED if model_name(a, b) in set(runs["model"])]
    rng = np.random.default_rng(seed)
    tail = 100 * (1 - LEVEL) / 2
    rows = []
    for scope, scope_envs in scopes:
        for model in models:
            groups = [runs[(runs["env"] == e) & (runs["model"] == model)]["norm"].to_numpy(float) for e in scope_envs]
            row = {"scope": scope, "model": model, "envs": ",".join(scope_envs),
                   "have": ",".join(e for e, g in zip(scope_envs, groups, strict=True) if g.size),
                   "n_seeds": min(g.size for g in groups), "iqm": np.nan, "lo": np.nan, "hi": np.nan}
            if all(g.size and np.isfinite(g).all() for g in groups):
                point, draws = stratified_iqm(groups, rng, reps)
                row.update(iqm=point, lo=float(np.percentile(draws, tail)), hi=float(np.percentile(draws, 100 - tail)))
            rows.append(row)
    return pd.DataFrame(rows)


def plot_aggregate(runs: pd.DataFrame, norms: pd.DataFrame, out: Path, reps: int = 10_000) -> None:
    """aggregate_iqms() as bars, one panel per scope, the controls hatched beside the model
    they control; ``runs`` and ``norms`` as normalised_runs() gives them. The caption
    states the normalisation and its numbers per environment."""
    table = aggregate_iqms(runs, reps)
    envs = [e for e in ENVS if e in set(runs["env"])]
    scopes = list(dict.fromkeys(table["scope"]))
    models = list(dict.fromkeys(table["model"]))
    fig, axes = plt.subplots(1, len(scopes), figsize=(TEXT_W, 0.24 * len(models) + 1.2), sharey=True,
                             squeeze=False)
    y = np.arange(len(models))[::-1]  # the first model on top
    fewest = np.inf
    for ax, scope in zip(axes[0], scopes, strict=True):
        sub = table[table["scope"] == scope].set_index("model")
        for k, model in enumerate(models):
            r = sub.loc[model]
            if not np.isfinite(r["iqm"]):
                have = [env_title(e) for e in r["have"].split(",") if e]
                ax.text(0.02, y[k], f"runs in {', '.join(have)} only" if have else "no runs",
                        transform=ax.get_yaxis_transform(), fontsize=5.5, va="center", color="#666666")
                continue
            fewest = min(fewest, r["n_seeds"])
            control = MODEL_KEYS[model][1] in CONTROL_VARIANTS
            # the hatch is drawn in the edge colour: a dark one, or the controls' hatching is invisible
            ax.barh(y[k], r["iqm"], color=COLORS[model], alpha=0.85, height=0.7,
                    hatch="////" if control else None, edgecolor="#333333" if control else "white", lw=0)
            ax.errorbar(r["iqm"], y[k], xerr=[[r["iqm"] - r["lo"]], [r["hi"] - r["iqm"]]], fmt="none",
                        ecolor="black", capsize=2, elinewidth=0.8)
        for v in (0.0, 1.0):
            ax.axvline(v, color="#999999", lw=0.6, ls="-" if v == 0 else "--")
        n_envs = len(sub["envs"].iloc[0].split(","))
        ax.set_title(f"all {n_envs} environments" if scope == "all" else env_title(scope), fontsize=8)
        ax.tick_params(axis="x", labelsize=6.5)
        ax.grid(axis="x", alpha=0.3)
    axes[0, 0].set_yticks(y, models, fontsize=6.5)
    n_seeds = int(fewest) if np.isfinite(fewest) else 0
    interval = (f"{LEVEL:.0%} stratified-bootstrap CI" if n_seeds >= MIN_SEEDS_CI
                else f"stratified-bootstrap range ({n_seeds} seeds: not a {LEVEL:.0%} CI)").replace("%", " %")
    per_env = [f"{env_title(r.env)}: random {r.random:.4g} ({_source(r.random_source)}), best {r.best:.4g}"
               for r in norms.set_index("env").loc[envs].reset_index().itertuples()]
    caption = [f"IQM of normalised AS = (AS − random) / (best − random); whiskers: {interval}",
               "per environment, random = the mean return of the random-action warm-up episodes of its runs "
               "(those ending by learning_starts steps),",
               "best = its best run's AS (as erci.analysis.verdict): 1 = the best run, 0 = random play, "
               "below 0 = worse than random" + ("; hatched: controls" if any(
                   MODEL_KEYS[m][1] in CONTROL_VARIANTS for m in models) else ""),
               *["; ".join(per_env[i:i + 2]) for i in range(0, len(per_env), 2)]]
    fig.tight_layout(w_pad=0.4)
    fig.text(0.5, axes[0, 0].get_position().y0 - 0.09, caption[0], ha="center", va="top", fontsize=7)
    fig.text(0.5, axes[0, 0].get_position().y0 - 0.09 - 0.06, "\n".join(caption[1:]), ha="center", va="top",
             fontsize=6, color="#333333", linespacing=1.4)
    _save(fig, out, "aggregate")


def _source(text: str) -> str:
    """A normalisation source (normalisation.csv's random_source) in a few words."""
    if text.startswith("random warm-up episodes"):
        return text.replace("random warm-up episodes (n=", "").replace(")", " warm-up episodes")
    return text


@memoising  # a run's files are read by several passes
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.plots", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--tables", type=Path, required=True, help="directory written by erci.analysis.tables")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--controls", default=None,
                    help="run root of control runs kept outside --runs (e.g. the flat control's); default: "
                         "<root>/controls/raw/<profile> for --runs <root>/raw/<profile>, where it exists; "
                         "'none' for no controls beyond those under --runs")
    ap.add_argument("--window", type=int, default=10)
    add_envs_option(ap)
    args = ap.parse_args(argv)
    if not args.runs.is_dir():
        raise SystemExit(no_runs_error(args.runs, "no such directory"))
    if args.controls is None:
        controls = default_controls(args.runs)
    elif args.controls == "none":
        controls = None
    else:
        controls = Path(args.controls)
        if not controls.is_dir():
            raise SystemExit(f"error: --controls {controls}: no such directory")
    warn_absent_envs(args.runs, args.envs)
    curves = load_curves(args.runs, args.window, args.envs, controls)
    if not curves:
        raise SystemExit(no_runs_error(args.runs, "no runs (episodes.csv) under it" + of_envs(args.envs)))
    plot_curves(curves, args.out, args.window)
    plot_improvements(args.tables, args.out)
    try:
        runs, norms = normalised_runs(args.runs, args.envs, controls, args.window)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    if runs.empty:
        print("warning: no finished runs (summary.json); skipping the aggregate plot", file=sys.stderr)
    else:
        plot_aggregate(runs, norms, args.out)
    print(f"figures written to {args.out}" + (f" (controls from {controls})" if controls else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
