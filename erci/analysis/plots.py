"""Figures from the runs on disk: learning curves, Table 2/3 bars, an aggregate plot.

    python -m erci.analysis.plots --runs results/raw/quick --tables results/tables/quick \
        --out results/figures/quick

Writes PNG and PDF of: ``curves_<env>`` (one column wide, DDPG above TD3) and
``curves_all`` (text width, algorithms in rows, environments in columns): the 10-episode
moving average of the return that BS/SAS use, one colour per replay variant, mean over
seeds with a band that says what it is (the range over seeds below 5 seeds, else a 95 %
bootstrap CI of the mean); ``improvements`` (Tables 2 and 3: ours with their seed
interval, the paper's changes recomputed from its own Table 1, its printed values marked
where they fall outside what Table 1's integer rounding allows); ``aggregate`` (IQM over
environments and seeds of min-max-normalised per-run AS with stratified-bootstrap
intervals, the rliable protocol; rliable itself does not import beside pandas 3, through
its dependency arch, so the two functions are written here). Files are written without
timestamps, so rebuilding from the same runs leaves them byte for byte the same.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from erci.analysis.runs import (  # noqa: E402
    ENVS,
    MODEL_NAMES,
    MODELS,
    add_envs_option,
    find_runs,
    load_episodes,
    model_name,
    no_runs_error,
    of_envs,
    parse_run_dir,
    warn_absent_envs,
)
from erci.analysis.tables import (  # noqa: E402
    MIN_SEEDS_CI,
    PAIRS_T2,
    PAIRS_T3,
    PAPER_T2,
    PAPER_T3,
    load_paper_table1,
    relative_changes,
)
from erci.metrics import METRICS, moving_average  # noqa: E402

# One colour per replay variant (Okabe-Ito, distinguishable in colour-blind vision and
# in greyscale by line style); algorithms get separate panels.
VARIANT_COLORS = {"uniform": "#000000", "per": "#0072B2", "erci": "#D55E00", "perci": "#009E73"}
VARIANT_LABELS = {"uniform": "uniform", "per": "PER", "erci": "ERCI", "perci": "PERCI"}
VARIANT_STYLES = {"uniform": "-", "per": "-", "erci": "--", "perci": "--"}
ALGOS = {"ddpg": "DDPG", "td3": "TD3"}
MODEL_VARIANT = {m: b for (a, b), m in MODEL_NAMES.items()}
COLORS = {m: VARIANT_COLORS[MODEL_VARIANT[m]] for m in MODELS}
# Paper widths in inches (a two-column paper: one column, the full text width).
COLUMN_W, TEXT_W = 3.4, 7.0
# Printed-value check: Table 1 is printed in integers, so each recomputed change may move by
# what rounding every entry by up to 0.5 allows; a printed value outside that is marked.
ROUNDING = 0.5


def _save(fig, out: Path, name: str) -> None:  # noqa: ANN001
    """PNG + PDF, byte-identical when nothing changed (no creation date in the PDF)."""
    save_figure(fig, out, name)


def save_figure(fig, out: Path, name: str, dpi: int = 200) -> None:  # noqa: ANN001
    """Write ``name``.png and .pdf deterministically: no timestamp, so rebuilding a figure
    from the same data leaves a tracked file unmodified."""
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / f"{name}.png", dpi=dpi, bbox_inches="tight", metadata={"Software": None})
    fig.savefig(out / f"{name}.pdf", bbox_inches="tight", metadata={"CreationDate": None, "Producer": None,
                                                                      "Creator": None})
    plt.close(fig)


def load_curves(root: Path, window: int, envs: list[str] | None = None) -> dict[tuple[str, str], list[np.ndarray]]:
    """(env, model) -> the moving-average return curve of every run (of ``envs``, default all)."""
    curves: dict[tuple[str, str], list[np.ndarray]] = {}
    for run_dir in find_runs(root, envs):
        ids = parse_run_dir(run_dir)
        df = load_episodes(run_dir)
        if len(df) == 0:
            continue
        model = model_name(str(ids["algo"]), str(ids["buffer"]))
        if model not in MODELS:  # placebo controls: drawn by erci.analysis.verdict_plots
            continue
        curves.setdefault((str(ids["env"]), model), []).append(moving_average(df["return"].to_numpy(), window))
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


def _plot_panel(ax, curves: dict, env: str, algo: str, window: int, rng: np.random.Generator) -> set[str]:  # noqa: ANN001
    """The four replay variants of one algorithm in one environment; returns the band kinds drawn."""
    kinds = set()
    for buffer, color in VARIANT_COLORS.items():
        runs = curves.get((env, MODEL_NAMES[(algo, buffer)]))
        if not runs:
            continue
        n = min(len(r) for r in runs)
        arr = np.stack([r[:n] for r in runs])
        x = np.arange(window, window + n)
        ax.plot(x, arr.mean(0), VARIANT_STYLES[buffer], color=color, lw=1.1, label=VARIANT_LABELS[buffer])
        if len(runs) > 1:
            lo, hi, kind = band(arr, rng)
            ax.fill_between(x, lo, hi, color=color, alpha=0.15, lw=0)
            kinds.add(kind)
    ax.grid(alpha=0.3, lw=0.5)
    ax.tick_params(labelsize=7)
    return kinds


def _legend(fig, kinds: set[str], ncol: int = 4, y: float = 1.0) -> None:  # noqa: ANN001
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, ls=VARIANT_STYLES[b], lw=1.3, label=VARIANT_LABELS[b])
               for b, c in VARIANT_COLORS.items()]
    title = "mean over seeds; band: " + (", ".join(sorted(kinds)) if kinds else "none (one seed)")
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, y), ncol=ncol, fontsize=7,
               title=title, title_fontsize=7, frameon=False)


def plot_curves(curves: dict, out: Path, window: int) -> None:
    """curves_<env> at one column's width (DDPG above TD3) and curves_all at the text width."""
    envs = [e for e in ENVS if any(k[0] == e for k in curves)]
    for env in envs:
        rng = np.random.default_rng(0)
        fig, axes = plt.subplots(2, 1, figsize=(COLUMN_W, 3.6), sharex=True)
        kinds: set[str] = set()
        for ax, (algo, title) in zip(axes, ALGOS.items(), strict=True):
            kinds |= _plot_panel(ax, curves, env, algo, window, rng)
            ax.set_title(f"{title}, {env}", fontsize=8)
            ax.set_ylabel(f"return, MA({window})", fontsize=7)
        axes[-1].set_xlabel("episode", fontsize=7)
        fig.tight_layout()
        _legend(fig, kinds, ncol=4, y=0.98)
        _save(fig, out, f"curves_{env}")
    rng = np.random.default_rng(0)
    fig, axes = plt.subplots(2, len(envs), figsize=(TEXT_W, 3.4), squeeze=False)
    kinds = set()
    for j, env in enumerate(envs):
        for i, (algo, title) in enumerate(ALGOS.items()):
            ax = axes[i, j]
            kinds |= _plot_panel(ax, curves, env, algo, window, rng)
            if i == 0:
                ax.set_title(env, fontsize=8)
            if j == 0:
                ax.set_ylabel(f"{title}\nreturn, MA({window})", fontsize=7)
            if i == 1:
                ax.set_xlabel("episode", fontsize=7)
    fig.tight_layout(w_pad=0.6, h_pad=0.6)
    _legend(fig, kinds, ncol=4, y=0.98)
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


def plot_improvements(tables: Path, out: Path) -> None:
    """Tables 2/3 as bars: ours with their seed interval, the paper's recomputed from its
    Table 1, and its printed value marked where it disagrees with that recomputation."""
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
                        f"{', '.join(envs)})")
    fig, axes = plt.subplots(1, 4, figsize=(TEXT_W, 2.5), sharey=False)
    x = np.arange(len(models))
    for ax, m in zip(axes, METRICS, strict=True):
        sub = d[d["metric"] == m].set_index("model").loc[models]
        colors = [COLORS[k] for k in models]
        ax.bar(x - 0.2, sub["ours"], 0.4, color=colors, label="ours")
        err = np.array([sub["ours"] - sub["lo"], sub["hi"] - sub["ours"]])
        if np.isfinite(err).any():
            ax.errorbar(x - 0.2, sub["ours"], yerr=np.where(np.isfinite(err), err, 0), fmt="none",
                        ecolor="#444444", elinewidth=0.8, capsize=2)
        ax.bar(x + 0.2, sub["recomputed"], 0.4, color="white", edgecolor=colors, hatch="////", lw=0.8,
               label=paper_label)
        bad = sub["disagrees"].to_numpy()
        if bad.any():
            ax.scatter((x + 0.2)[bad], sub["printed"].to_numpy()[bad], marker="x", color="black", s=22, lw=1.2,
                       zorder=4, label="paper, printed (disagrees)")
        ax.axhline(0, color="black", lw=0.6)
        ax.set_xticks(x, [k.replace("-", "-\n", 1) for k in models], fontsize=6.5)
        ax.set_title(f"{m} change (%)" + (", lower better" if m == "SAS" else ""), fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(axis="y", alpha=0.3, lw=0.5)
    kinds = {str(k) for k in d["interval"] if isinstance(k, str) and k}
    n = d["n"].dropna()
    whisk = ("whiskers: " + "; ".join(sorted(kinds)) + (f", n = {int(n.min())} seeds per cell" if len(n) else "")
             if kinds else "no seed interval (built from a Table 1)")
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(facecolor="#888888", label="ours"),
               Patch(facecolor="white", edgecolor="#555555", hatch="////", label=paper_label)]
    if len(envs) == len(ENVS):
        handles.append(Line2D([], [], marker="x", color="black", ls="none", label="paper, printed, where it disagrees"))
    labels = [h.get_label() for h in handles]
    fig.tight_layout()
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.98), ncol=3, fontsize=7,
               frameon=False, title=f"Tables 2-3, mean over environments; {whisk}", title_fontsize=7)
    _save(fig, out, "improvements")


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean (Agarwal et al. 2021): mean of the middle 50 % of all scores."""
    v = np.sort(np.asarray(scores, dtype=float).ravel())
    n = v.size
    lo, hi = int(np.floor(0.25 * n)), int(np.ceil(0.75 * n))
    return float(v[lo:hi].mean())


def stratified_bootstrap_iqm(mat: np.ndarray, rng: np.random.Generator, reps: int = 2000) -> tuple[float, float]:
    """95 % interval of the IQM, resampling runs (rows) independently within each task (column)."""
    n_runs, n_tasks = mat.shape
    stats = np.empty(reps)
    for b in range(reps):
        rows = rng.integers(0, n_runs, size=(n_runs, n_tasks))
        stats[b] = iqm(np.take_along_axis(mat, rows, axis=0))
    return float(np.percentile(stats, 2.5)), float(np.percentile(stats, 97.5))


def plot_aggregate(runs: pd.DataFrame, out: Path) -> None:
    done = runs[runs["complete"]]
    envs = [e for e in ENVS if e in set(done["env"])]
    seeds = sorted(done["seed"].unique())
    scores: dict[str, np.ndarray] = {}
    for model in MODELS:
        mat = np.full((len(seeds), len(envs)), np.nan)
        for j, env in enumerate(envs):
            cell = done[done["env"] == env]
            lo, hi = cell["AS"].min(), cell["AS"].max()
            for i, s in enumerate(seeds):
                v = cell[(cell["model"] == model) & (cell["seed"] == s)]["AS"]
                if len(v) and hi > lo:
                    mat[i, j] = (float(v.iloc[0]) - lo) / (hi - lo)
        if np.isfinite(mat).all():
            scores[model] = mat
    if not scores:
        print("warning: no model has every (seed, env) cell; skipping the aggregate plot", file=sys.stderr)
        return
    rng = np.random.default_rng(0)
    names = list(scores)
    point = {n: iqm(scores[n]) for n in names}
    ci = {n: stratified_bootstrap_iqm(scores[n], rng) for n in names}
    fig, ax = plt.subplots(figsize=(COLUMN_W, 2.6))
    names = names[::-1]  # the first model on top
    y = np.arange(len(names))
    ax.barh(y, [point[n] for n in names], color=[COLORS[n] for n in names], alpha=0.8)
    ax.errorbar([point[n] for n in names], y,
                xerr=np.array([[point[n] - ci[n][0], ci[n][1] - point[n]] for n in names]).T,
                fmt="none", ecolor="black", capsize=3)
    ax.set_yticks(y, names, fontsize=7)
    ax.tick_params(axis="x", labelsize=7)
    interval = ("95 % stratified-bootstrap CI" if len(seeds) >= MIN_SEEDS_CI
                else f"stratified-bootstrap range; {len(seeds)} seeds: not a 95 % CI")
    ax.set_xlabel(f"IQM of min-max normalised AS\n({interval})", fontsize=7)
    n_envs = f"{len(envs)} environment" + ("" if len(envs) == 1 else "s")
    n_seeds = f"{len(seeds)} seed" + ("" if len(seeds) == 1 else "s")
    ax.set_title(f"Aggregate over {n_envs} × {n_seeds}", fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    _save(fig, out, "aggregate")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.plots", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--tables", type=Path, required=True, help="directory written by erci.analysis.tables")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--window", type=int, default=10)
    add_envs_option(ap)
    args = ap.parse_args(argv)
    if not args.runs.is_dir():
        raise SystemExit(no_runs_error(args.runs, "no such directory"))
    warn_absent_envs(args.runs, args.envs)
    curves = load_curves(args.runs, args.window, args.envs)
    if not curves:
        raise SystemExit(no_runs_error(args.runs, "no runs (episodes.csv) under it" + of_envs(args.envs)))
    plot_curves(curves, args.out, args.window)
    plot_improvements(args.tables, args.out)
    runs_csv = args.tables / "runs.csv"
    if runs_csv.exists():
        per_run = pd.read_csv(runs_csv)
        plot_aggregate(per_run[per_run["env"].isin(args.envs)] if args.envs else per_run, args.out)
    print(f"figures written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
