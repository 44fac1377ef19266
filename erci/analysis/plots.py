"""Figures from the runs on disk: learning curves, Table 2/3 bars, an aggregate plot.

    python -m erci.analysis.plots --runs results/raw/quick --tables results/tables/quick \
        --out results/figures/quick

Writes PNG and PDF of: ``curves_<env>`` and ``curves_all`` (the 10-episode moving average
of the return that BS/SAS use, mean over seeds with a min-max band), ``improvements``
(Tables 2 and 3, ours beside the paper's), ``aggregate`` (IQM over environments and
seeds of min-max-normalised per-run AS with 95 % stratified-bootstrap intervals, the
rliable protocol; rliable itself does not import beside pandas 3, through its
dependency arch, so the two functions are written here).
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

from erci.analysis.runs import ENVS, MODELS, find_runs, load_episodes, model_name, parse_run_dir  # noqa: E402
from erci.analysis.tables import PAPER_T2, PAPER_T3  # noqa: E402
from erci.metrics import METRICS, moving_average  # noqa: E402

COLORS = {"DDPG": "#1f77b4", "DDPG-ERCI": "#ff7f0e", "TD3": "#2ca02c", "TD3-ERCI": "#d62728",
          "DDPG-PER": "#9467bd", "DDPG-PERCI": "#8c564b", "TD3-PER": "#e377c2", "TD3-PERCI": "#17becf"}
STYLES = {m: ("-" if "CI" in m else "--") for m in MODELS}


def _save(fig, out: Path, name: str) -> None:  # noqa: ANN001
    out.mkdir(parents=True, exist_ok=True)
    for ext in ("png", "pdf"):
        fig.savefig(out / f"{name}.{ext}", dpi=130, bbox_inches="tight")
    plt.close(fig)


def load_curves(root: Path, window: int) -> dict[tuple[str, str], list[np.ndarray]]:
    curves: dict[tuple[str, str], list[np.ndarray]] = {}
    for run_dir in find_runs(root):
        ids = parse_run_dir(run_dir)
        df = load_episodes(run_dir)
        if len(df) == 0:
            continue
        curves.setdefault((str(ids["env"]), model_name(str(ids["algo"]), str(ids["buffer"]))), []).append(
            moving_average(df["return"].to_numpy(), window))
    return curves


def _plot_env(ax, curves: dict, env: str, window: int) -> None:  # noqa: ANN001
    for model in MODELS:
        runs = curves.get((env, model))
        if not runs:
            continue
        n = min(len(r) for r in runs)
        arr = np.stack([r[:n] for r in runs])
        x = np.arange(window, window + n)
        ax.plot(x, arr.mean(0), STYLES[model], color=COLORS[model], lw=1.4, label=f"{model} ({len(runs)})")
        if len(runs) > 1:
            ax.fill_between(x, arr.min(0), arr.max(0), color=COLORS[model], alpha=0.12, lw=0)
    ax.set_title(env)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"return, MA({window})")
    ax.grid(alpha=0.3)


def plot_curves(curves: dict, out: Path, window: int) -> None:
    envs = [e for e in ENVS if any(k[0] == e for k in curves)]
    for env in envs:
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        _plot_env(ax, curves, env, window)
        ax.legend(fontsize=7, ncol=2, title="model (seeds)", title_fontsize=7)
        _save(fig, out, f"curves_{env}")
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    for ax, env in zip(axes.flat, envs, strict=False):
        _plot_env(ax, curves, env, window)
    handles, labels = next(iter(axes.flat)).get_legend_handles_labels()
    for ax in axes.flat[len(envs):]:
        ax.axis("off")
    axes.flat[-1].legend(handles, [lb.split(" (")[0] for lb in labels], loc="center", fontsize=10,
                         title="mean over seeds, band = min-max")
    fig.suptitle("Learning curves (moving average of the training return)")
    fig.tight_layout()
    _save(fig, out, "curves_all")


def plot_improvements(tables: Path, out: Path) -> None:
    frames = []
    for name, paper in (("table2", PAPER_T2), ("table3", PAPER_T3)):
        path = tables / f"{name}.csv"
        if not path.exists():
            print(f"warning: {path} missing; run `make tables` first", file=sys.stderr)
            return
        df = pd.read_csv(path)
        for _, r in df.iterrows():
            for m in METRICS:
                frames.append({"model": r["model"], "metric": m, "ours": r[m], "paper": paper[r["model"]][m]})
    d = pd.DataFrame(frames)
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.2))
    models = list(dict.fromkeys(d["model"]))
    x = np.arange(len(models))
    for ax, m in zip(axes, METRICS, strict=True):
        sub = d[d["metric"] == m].set_index("model").loc[models]
        ax.bar(x - 0.2, sub["ours"], 0.4, label="ours", color=[COLORS[k] for k in models])
        ax.bar(x + 0.2, sub["paper"], 0.4, label="paper", color="white", edgecolor=[COLORS[k] for k in models],
               hatch="//")
        ax.axhline(0, color="black", lw=0.8)
        ax.set_xticks(x, models, rotation=30, ha="right", fontsize=8)
        ax.set_title(f"{m} change (%)" + (", lower is better" if m == "SAS" else ""))
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Tables 2 and 3: relative change over the base model, mean over environments")
    fig.tight_layout()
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
    fig, ax = plt.subplots(figsize=(6.5, 4))
    y = np.arange(len(names))
    ax.barh(y, [point[n] for n in names], color=[COLORS[n] for n in names], alpha=0.8)
    ax.errorbar([point[n] for n in names], y,
                xerr=np.array([[point[n] - ci[n][0], ci[n][1] - point[n]] for n in names]).T,
                fmt="none", ecolor="black", capsize=3)
    ax.set_yticks(y, names)
    ax.set_xlabel("IQM of min-max normalised AS over environments (95 % CI)")
    ax.set_title(f"Aggregate over {len(envs)} environments x {len(seeds)} seeds")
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
    args = ap.parse_args(argv)
    if not args.runs.exists():
        raise SystemExit(f"error: {args.runs}: no such directory")
    curves = load_curves(args.runs, args.window)
    if not curves:
        raise SystemExit(f"error: no runs (episodes.csv) under {args.runs}")
    plot_curves(curves, args.out, args.window)
    plot_improvements(args.tables, args.out)
    runs_csv = args.tables / "runs.csv"
    if runs_csv.exists():
        plot_aggregate(pd.read_csv(runs_csv), args.out)
    print(f"figures written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
