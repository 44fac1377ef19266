"""The verdict's per-run scores from the run directories: each finished run's AS/BS/SAS/ACS
and the per-environment normalisation (random warm-up floor, best run). Read by the
verdict, the readings and the figures alike, so none of them imports another."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.metrics import METRICS
from erci.analysis.runs import recorded_config, scored_runs
from erci.run.layout import is_finished


def load_runs(root: Path, window: int = 10, envs: list[str] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per finished run (of ``envs``, default all): env, arm (``<algo>-<buffer>``), seed and
    AS/BS/SAS/ACS; and per environment the normalisation's random floor (warm-up episodes)
    and its source."""
    rows, warm = [], []
    profiles: set[str] = set()
    for run_dir, ids, df, m in scored_runs(root, window, envs):
        if not is_finished(run_dir):
            print(f"warning: {run_dir}: unfinished (no summary.json), left out", file=sys.stderr)
            continue
        profiles.add(str(ids["profile"]))
        rows.append({"env": ids["env"], "arm": f"{ids['algo']}-{ids['buffer']}", "seed": ids["seed"],
                     **{k: getattr(m, k) for k in METRICS}, "episodes": m.episodes, "run_dir": str(run_dir)})
        starts = _learning_starts(run_dir)
        # An episode is a random-policy one when it ended by learning_starts env steps
        # (erci.train acts uniformly at random before then).
        random_eps = df["return"][df["env_steps"] <= starts] if starts is not None else df["return"].iloc[:0]
        warm.append(pd.DataFrame({"env": ids["env"], "return": random_eps.to_numpy()}))
    runs = pd.DataFrame(rows)
    if runs.empty:
        return runs, pd.DataFrame()
    if len(profiles) > 1:
        raise ValueError(f"{root}: runs of several profiles ({', '.join(sorted(profiles))}); "
                         "point --runs at one profile's directory, e.g. results/raw/paper")
    warm_df = pd.concat(warm) if warm else pd.DataFrame(columns=["env", "return"])
    norms = []
    for env, cell in runs.groupby("env"):
        w = warm_df[warm_df["env"] == env]["return"]
        best, worst = float(cell["AS"].max()), float(cell["AS"].min())
        if len(w) and float(w.mean()) < best:
            floor, source = float(w.mean()), f"random warm-up episodes (n={len(w)})"
        elif len(w):
            floor, source = worst, f"worst run's AS (random warm-up mean {w.mean():.4g} >= best run)"
        else:
            floor, source = worst, "worst run's AS (no warm-up episode)"
        norms.append({"env": env, "random": floor, "random_source": source, "best": best})
    return runs, pd.DataFrame(norms)


def _learning_starts(run_dir: Path) -> int | None:
    return (recorded_config(run_dir).get("env") or {}).get("learning_starts")


def normalise(runs: pd.DataFrame, norms: pd.DataFrame) -> pd.Series:
    """Each run's AS as (AS - random) / (best - random) of its environment; NaN where
    best <= random (no run beats the random policy: nothing to scale by)."""
    n = runs[["env", "AS"]].merge(norms, on="env", how="left")
    span = (n["best"] - n["random"]).to_numpy(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(span > 0, (n["AS"].to_numpy(float) - n["random"].to_numpy(float)) / span, np.nan)
    return pd.Series(v, index=runs.index)
