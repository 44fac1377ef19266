"""Table 1's statistics and the relative changes of Tables 2-3, from per-run metrics.

The numbers only: ``erci.analysis.tables`` formats and writes them, ``erci.analysis.noise``
measures how far they move between seed halves and CPUs. Both import this module, which
imports neither (that is what keeps analysis/ free of import cycles).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from erci.analysis.metrics import METRICS
from erci.analysis.runs import ENVS, MODEL_NAMES, MODELS
from erci.analysis.stats import DEFAULT_REPS, stratified_relative_change, stream

PAIRS_T2 = [("DDPG", "DDPG-ERCI"), ("TD3", "TD3-ERCI")]
PAIRS_T3 = [("DDPG-PER", "DDPG-PERCI"), ("TD3-PER", "TD3-PERCI")]
# The paper's printed Tables 2 and 3 (percent).
PAPER_T2 = {"DDPG-ERCI": {"AS": 20.70, "BS": 13.80, "SAS": -22.99, "ACS": 22.96},
            "TD3-ERCI": {"AS": 8.92, "BS": 14.96, "SAS": -7.28, "ACS": 7.85}}
PAPER_T3 = {"DDPG-PERCI": {"AS": 24.52, "BS": 26.93, "SAS": -0.45, "ACS": 22.78},
            "TD3-PERCI": {"AS": 10.88, "BS": 6.52, "SAS": -1.83, "ACS": 9.54}}
# The paper's Table 1 in long form, shipped inside the package (erci/data) so a clone
# with nothing beside it still has the paper's column.
PAPER_TABLE1 = Path(__file__).resolve().parents[1] / "data" / "paper_table1.csv"
# Below this many seeds in a cell a bootstrap percentile interval is not a 95 % CI.
MIN_SEEDS_CI = 5

# A noise floor per (model, metric) of Tables 2/3, in percent, or None where unknown.
NoiseFloor = Callable[[str, str], float | None]


def load_paper_table1(path: Path = PAPER_TABLE1) -> pd.DataFrame:
    """The paper's Table 1 (long form: model, env, metric, value); an error if the file is absent."""
    if not path.is_file():
        raise FileNotFoundError(f"the paper's Table 1 is missing: {path} (it ships as erci/data/paper_table1.csv)")
    t = pd.read_csv(path)
    need = {"model", "env", "metric", "value"}
    if not need <= set(t.columns):
        raise ValueError(f"{path}: needs columns {sorted(need)}, has {list(t.columns)}")
    return t


def t_interval(values: np.ndarray) -> tuple[float, float]:
    """Student-t 95 % interval of the mean; NaN below 3 values (at n = 2 its half-width is
    12.7 standard errors: a number, but nothing anyone should read as a CI)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 3:
        return float("nan"), float("nan")
    half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size)
    return float(v.mean() - half), float(v.mean() + half)


def table1_from_runs(per_run: pd.DataFrame, seeds: list[int], paper: pd.DataFrame | None,
                     window: int = 10, envs: list[str] | None = None) -> tuple[pd.DataFrame, list[str]]:
    """Long-form Table 1 with its statistics, and the list of missing (model, env, seed)
    cells (of ``envs`` when given: the environments the table was asked for)."""
    rows, missing = [], []
    for model in MODELS:
        algo, buffer = next(k for k, v in MODEL_NAMES.items() if v == model)
        for env in ENVS:
            cell = per_run[(per_run["model"] == model) & (per_run["env"] == env) & per_run["complete"]]
            have = set(cell["seed"].tolist())
            if envs is None or env in envs:
                missing += [f"{model} {env} seed {s}" for s in seeds if s not in have]
            for metric in METRICS:
                vals = cell[metric].to_numpy(dtype=float)
                finite = vals[np.isfinite(vals)]
                lo, hi = t_interval(finite)
                floor = np.nan
                if metric == "SAS" and "episodes" in cell:
                    # a run shorter than the window has its floor at its own length
                    ep = cell["episodes"].to_numpy(dtype=float)[np.isfinite(vals)]
                    floor = float(np.minimum(window, ep).min()) if ep.size else np.nan
                    n_floor = int(np.sum(finite <= np.minimum(window, ep)))
                else:
                    n_floor = 0
                rows.append({"model": model, "algo": algo, "buffer": buffer, "env": env, "metric": metric,
                             "value": float(finite.mean()) if finite.size else np.nan,
                             "std": float(finite.std(ddof=1)) if finite.size > 1 else np.nan,
                             "n_seeds": int(finite.size), "n_expected": len(seeds),
                             "min": float(finite.min()) if finite.size else np.nan,
                             "max": float(finite.max()) if finite.size else np.nan,
                             "t95_lo": lo, "t95_hi": hi,
                             "floor": floor, "n_at_floor": n_floor,
                             "at_floor": bool(finite.size and n_floor == finite.size)})
    t1 = pd.DataFrame(rows)
    if paper is not None:
        t1 = t1.merge(paper.rename(columns={"value": "paper"})[["model", "env", "metric", "paper"]],
                      on=["model", "env", "metric"], how="left")
    return t1, missing


def relative_changes(t1: pd.DataFrame, pairs: list[tuple[str, str]]) -> pd.DataFrame:
    """Mean over environments of 100 * (new - base) / |base|, per model pair and metric.
    Where Table 1 has floor flags, ``SAS_n_floor_envs`` counts the environments in which
    both models sit at the SAS floor."""
    idx = t1.set_index(["model", "env", "metric"])
    val = idx["value"]
    floor = idx.get("at_floor", None)
    rows = []
    for base, new in pairs:
        row: dict[str, object] = {"model": new, "base": base}
        for metric in METRICS:
            changes = []
            for env in ENVS:
                b, n = val.get((base, env, metric), np.nan), val.get((new, env, metric), np.nan)
                if np.isfinite(b) and np.isfinite(n) and b != 0:
                    changes.append(100.0 * (n - b) / abs(b))
            row[metric] = float(np.mean(changes)) if changes else np.nan
            row[f"{metric}_n_envs"] = len(changes)
        if floor is not None:
            row["SAS_n_floor_envs"] = int(sum(bool(floor.get((base, env, "SAS"), False))
                                              and bool(floor.get((new, env, "SAS"), False)) for env in ENVS))
        rows.append(row)
    return pd.DataFrame(rows)


def seed_spread(per_run: pd.DataFrame, pairs: list[tuple[str, str]], reps: int = DEFAULT_REPS,
                seed: int = 0) -> pd.DataFrame:
    """Per Table 2/3 entry: the 2.5-97.5 percentiles of the verdict's stratified bootstrap
    of the mean relative change over seeds (erci.analysis.stats.stratified_relative_change,
    with the stream erci.analysis.verdict.improvements draws for the same arms and
    environments, so the table's interval is improvements.csv's), the fewest seeds in any
    cell used, and whether the interval may be called a 95 % CI (every cell has >=
    MIN_SEEDS_CI seeds) and excludes 0."""
    rows = []
    done = per_run[per_run["complete"]]
    arm_of = {m: f"{a}-{b}" for (a, b), m in MODEL_NAMES.items()}
    for base, new in pairs:
        row: dict[str, object] = {"model": new}
        for metric in METRICS:
            a, b, envs = [], [], []
            for env in ENVS:
                x = done[(done["model"] == new) & (done["env"] == env)][metric].dropna().to_numpy(float)
                y = done[(done["model"] == base) & (done["env"] == env)][metric].dropna().to_numpy(float)
                if x.size and y.size:
                    a.append(x)
                    b.append(y)
                    envs.append(env)
            lo = hi = float("nan")
            if envs:
                _, lo, hi = stratified_relative_change(a, b, stream(seed, "change", metric, arm_of[new], arm_of[base],
                                                                    *envs), reps)
            n_min = min((v.size for v in a + b), default=0)
            is_ci = bool(envs) and n_min >= MIN_SEEDS_CI
            row[f"{metric}_lo"], row[f"{metric}_hi"] = float(lo), float(hi)
            row[f"{metric}_n_seeds_min"] = int(n_min)
            row[f"{metric}_interval"] = "bootstrap 95% CI" if is_ci else "bootstrap range (too few seeds for a CI)"
            row[f"{metric}_significant"] = bool(is_ci and np.isfinite(lo) and (lo > 0 or hi < 0))
        rows.append(row)
    return pd.DataFrame(rows)
