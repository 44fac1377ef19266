"""Learning curves of the verdict: per environment, one panel per algorithm, each arm's
moving-average training return (the window of BS/SAS), mean over seeds with a 95 %
bootstrap band over seeds (seeds resampled with replacement, the band is the 2.5-97.5
percentile of the resampled mean at each episode). Below the verdict's minimum seed count
(5) a bootstrap over so few seeds is no 95 % interval, so the band is then the range over
the seeds, and the title says which. Runs of one arm are cut to the shortest of them so
every point averages the same seeds. Models are drawn and named as in every figure of
erci.analysis.plots (one colour and line style per replay variant, the display names of
erci.analysis.runs.model_name: TD3-ERCI, TD3-ERCI-placebo, ...)."""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from erci.analysis.metrics import moving_average
from erci.analysis.plots import VARIANT_COLORS, VARIANT_STYLES, plateau_from
from erci.analysis.runs import load_episodes, model_name
from erci.run.layout import find_runs, is_finished, parse_run_dir

BUFFERS = ("uniform", "per", "erci", "perci")


def _stacked(curves: list[np.ndarray]) -> np.ndarray:
    """The runs' curves as one (runs, points) array, cut to the shortest run."""
    n = min(len(c) for c in curves)
    return np.stack([np.asarray(c[:n], float) for c in curves])


def _name(algo: str, buffer: str) -> str:
    """A run directory's model as the tables name it; ``<algo>-<buffer>`` for a --placebo
    buffer that is none of the known controls."""
    try:
        return model_name(algo, buffer)
    except ValueError:
        return f"{algo}-{buffer}"


def curve_band(curves: list[np.ndarray], rng: np.random.Generator, reps: int = 2000,
               level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over runs and the bootstrap band (over runs) at each point; the curves are cut
    to the shortest. With one run the band is the curve itself."""
    mat = _stacked(curves)
    mean = mat.mean(axis=0)
    if len(curves) < 2:
        return mean, mean, mean
    idx = rng.integers(0, len(curves), size=(reps, len(curves)))
    boot = mat[idx].mean(axis=1)
    tail = 100 * (1 - level) / 2
    return mean, np.percentile(boot, tail, axis=0), np.percentile(boot, 100 - tail, axis=0)


def curve_range(curves: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, minimum and maximum over runs at each point (cut to the shortest run)."""
    mat = _stacked(curves)
    return mat.mean(axis=0), mat.min(axis=0), mat.max(axis=0)


def load(root: Path, window: int, envs: Collection[str] | None = None) -> dict[tuple[str, str, str], list[np.ndarray]]:
    """(env, algo, buffer) -> the finished runs' moving-average return curves (of ``envs``,
    default all)."""
    out: dict[tuple[str, str, str], list[np.ndarray]] = {}
    for run_dir in find_runs(root, envs):
        if not is_finished(run_dir):
            continue
        ids = parse_run_dir(run_dir)
        df = load_episodes(run_dir)
        if df.empty:
            continue
        key = (str(ids["env"]), str(ids["algo"]), str(ids["buffer"]))
        out.setdefault(key, []).append(moving_average(df["return"].to_numpy(), window))
    return out


def plot_curves(root: Path, out: Path, window: int = 10, placebo: str = "erci_placebo",
                seed: int = 0, min_seeds: int = 5, envs: Collection[str] | None = None) -> list[Path]:
    """Write ``verdict_curves_<env>.png`` for every environment under ``root`` (of ``envs``,
    default all); returns the paths. An environment where some arm has fewer than
    ``min_seeds`` seeds gets range bands."""
    curves = load(root, window, envs)
    rng = np.random.default_rng(seed)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for env in sorted({k[0] for k in curves}):
        algos = [a for a in ("ddpg", "td3") if any(k[0] == env and k[1] == a for k in curves)]
        fewest = min(len(v) for k, v in curves.items() if k[0] == env)
        bootstrap = fewest >= min_seeds
        zoom_from = plateau_from(max(len(c) for k, v in curves.items() if k[0] == env for c in v) + window - 1)
        # Row 1: the whole run. Row 2: the same curves from the first fifth of the episodes
        # on, with the y-axis fitted to them: the random warm-up spans most of row 1's
        # y-range and flattens the differences the verdict is about.
        fig, axes = plt.subplots(2, len(algos), figsize=(6 * len(algos), 7), squeeze=False)
        for ax in axes[0][1:]:
            ax.sharey(axes[0][0])  # the zoomed row keeps one y-range per algorithm
        for j, algo in enumerate(algos):
            for buffer in (*BUFFERS, placebo):
                runs = curves.get((env, algo, buffer))
                if not runs:
                    continue
                mean, lo, hi = curve_band(runs, rng) if bootstrap else curve_range(runs)
                x = np.arange(mean.size) + window  # MA_t sits at the episode ending its window
                color = VARIANT_COLORS.get(buffer, "#7f7f7f")
                label = f"{_name(algo, buffer)} ({len(runs)} seeds)"
                ls = VARIANT_STYLES.get(buffer, ":")
                tail = x >= zoom_from
                for ax, keep in ((axes[0][j], slice(None)), (axes[1][j], tail)):
                    ax.plot(x[keep], mean[keep], color=color, lw=1.4, label=label, ls=ls)
                    ax.fill_between(x[keep], lo[keep], hi[keep], color=color, alpha=0.15, lw=0)
            axes[0][j].set_title(f"{model_name(algo, 'uniform')}, whole run")
            axes[1][j].set_title(f"{model_name(algo, 'uniform')}, from episode {zoom_from} on (y zoomed)",
                                 fontsize=9)
            for ax in axes[:, j]:
                ax.set_xlabel("episode")
                ax.grid(alpha=0.3)
            axes[0][j].legend(fontsize=7, loc="best")
        for ax in axes[:, 0]:
            ax.set_ylabel(f"return ({window}-episode moving average)")
        band = ("95 % bootstrap band over seeds" if bootstrap
                else f"band: range over seeds (an arm has {fewest} < {min_seeds} seeds: too few for a 95 % interval)")
        fig.suptitle(f"{env.capitalize()}: mean over seeds, {band}", fontsize=10)
        fig.tight_layout()
        path = out / f"verdict_curves_{env}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written
