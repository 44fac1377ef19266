"""The noise floor of Tables 2-3: how much an entry moves when nothing but chance changes.

An entry of Table 2/3 is a relative change (new - base) / |base| in percent, averaged over
the environments (:func:`erci.analysis.tables.relative_changes`). Two estimates of how much
it moves for no reason, each computed with the tables' own functions:

- *seed halves*: the seeds are split into two disjoint halves (seed 0 against seed 1 at
  two seeds), the entry is computed from each half's runs alone, and the floor is the mean
  absolute difference over the splits. Each half has half the seeds, so this overstates the
  difference two full replicates would show (by about sqrt(2) for mean-like statistics):
  a conservative floor.
- *hardware*: where the same grid was also run on another machine (``other``), the
  absolute difference between the entry computed on each.

``floor`` is the larger of the two that exist. An entry whose magnitude is inside its floor
means nothing at these seeds. No significance is claimed from it.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from erci.analysis.metrics import METRICS
from erci.analysis.table1 import PAIRS_T2, PAIRS_T3, NoiseFloor, relative_changes, table1_from_runs

PAIRS = PAIRS_T2 + PAIRS_T3


def table_entries(per_run: pd.DataFrame) -> pd.DataFrame:
    """Tables 2 and 3 (one row per new model, a column per metric) from finished runs."""
    done = per_run[per_run["complete"]] if "complete" in per_run else per_run
    seeds = sorted(int(s) for s in done["seed"].unique())
    t1, _ = table1_from_runs(done, seeds, None)
    return relative_changes(t1, PAIRS)


def seed_splits(seeds: list[int], max_splits: int = 20,
                rng: np.random.Generator | None = None) -> list[tuple[list[int], list[int]]]:
    """Disjoint halves (A, B) of ``seeds`` (A the smaller at an odd count), each unordered
    split once; at most ``max_splits`` of them, drawn with ``rng`` when there are more."""
    seeds = sorted(seeds)
    if len(seeds) < 2:
        return []
    k = len(seeds) // 2
    splits = []
    for a in itertools.combinations(seeds, k):
        b = [s for s in seeds if s not in a]
        if len(a) == len(b) and seeds[0] not in a:
            continue  # the same split as (b, a)
        splits.append((list(a), b))
    if len(splits) > max_splits:
        rng = rng or np.random.default_rng(0)
        splits = [splits[i] for i in sorted(rng.choice(len(splits), max_splits, replace=False))]
    return splits


def seed_half_changes(per_run: pd.DataFrame, max_splits: int = 20,
                      rng: np.random.Generator | None = None) -> pd.DataFrame:
    """Per split, model and metric: the Table 2/3 entry from each seed half and their
    absolute difference (columns model, base, metric, half_a, half_b, value_a, value_b, diff)."""
    done = per_run[per_run["complete"]] if "complete" in per_run else per_run
    rows = []
    for a, b in seed_splits(sorted(int(s) for s in done["seed"].unique()), max_splits, rng):
        ta = table_entries(done[done["seed"].isin(a)]).set_index("model")
        tb = table_entries(done[done["seed"].isin(b)]).set_index("model")
        for model in ta.index:
            for metric in METRICS:
                va, vb = float(ta.loc[model, metric]), float(tb.loc[model, metric])
                rows.append({"model": model, "base": ta.loc[model, "base"], "metric": metric,
                             "half_a": ",".join(map(str, a)), "half_b": ",".join(map(str, b)),
                             "value_a": va, "value_b": vb, "diff": abs(va - vb)})
    return pd.DataFrame(rows, columns=["model", "base", "metric", "half_a", "half_b", "value_a", "value_b",
                                       "diff"])


def hardware_changes(per_run: pd.DataFrame, other: pd.DataFrame) -> pd.DataFrame:
    """Per model and metric: the entry from ``per_run`` and from ``other`` (the same grid
    run on other hardware) and their absolute difference."""
    ta, tb = table_entries(per_run).set_index("model"), table_entries(other).set_index("model")
    rows = []
    for model in ta.index:
        for metric in METRICS:
            va = float(ta.loc[model, metric])
            vb = float(tb.loc[model, metric]) if model in tb.index else np.nan
            rows.append({"model": model, "metric": metric, "value": va, "value_other": vb,
                         "diff": abs(va - vb)})
    return pd.DataFrame(rows)


def noise_table(per_run: pd.DataFrame, other: pd.DataFrame | None = None, max_splits: int = 20,
                rng: np.random.Generator | None = None) -> pd.DataFrame:
    """One row per Table 2/3 entry: ``seed_halves`` (mean |difference| between disjoint seed
    halves, NaN below 2 seeds), ``n_splits``, ``hardware`` (|difference| to ``other``, NaN
    without it) and ``floor``, the larger of the two that exist (NaN if neither)."""
    halves = seed_half_changes(per_run, max_splits, rng)
    hw = hardware_changes(per_run, other) if other is not None else None
    rows = []
    for base, model in PAIRS:
        for metric in METRICS:
            h = halves[(halves["model"] == model) & (halves["metric"] == metric)]["diff"].dropna()
            sh = float(h.mean()) if len(h) else np.nan
            hv = np.nan
            if hw is not None:
                m = hw[(hw["model"] == model) & (hw["metric"] == metric)]["diff"]
                hv = float(m.iloc[0]) if len(m) else np.nan
            known = [v for v in (sh, hv) if np.isfinite(v)]
            rows.append({"model": model, "base": base, "metric": metric, "seed_halves": sh,
                         "n_splits": int(len(h)), "hardware": hv, "floor": max(known) if known else np.nan})
    return pd.DataFrame(rows)


def table_noise_floor(per_run: pd.DataFrame, other: pd.DataFrame | None = None) -> NoiseFloor:
    """The noise floor of Tables 2-3 as ``floor(model, metric) -> percent or None``, for
    :func:`erci.analysis.tables.changes_table`. ``per_run`` is
    :func:`erci.analysis.runs.run_metrics` of the runs the tables are built from; ``other``
    the same for a second run of that grid on other hardware, where one exists."""
    t = noise_table(per_run, other).set_index(["model", "metric"])["floor"]

    def floor(model: str, metric: str) -> float | None:
        v = t.get((model, metric), np.nan)
        return float(v) if np.isfinite(v) else None

    return floor
