"""What the causal module did across a sweep, read from the runs' files.

    python -m erci.analysis.causal_stats summary results/reference/raw/quick
    python -m erci.analysis.causal_stats ess results/reference/raw/quick

``summary``: per environment, how many analyses ran, how many fell back (and why), how
many found at least one TSCF with a directed path to the return, and the time they took
(from every run's causal_records.jsonl). ``ess``: how many transitions the causal half of
ERCI/PERCI's batches really draws from, the effective sample size exp(H) of the causal
weight distribution as a fraction of the pool, per run after its first refresh (minimum,
median, last episode; from episodes.csv). Runs written before ``causal_ess`` was logged
get it from ``causal_weight_entropy`` (entropy / log N) and the pool size (env_steps; no
committed run fills its 10^6 capacity).
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd

from erci.run.episodes import read_episodes
from erci.run.layout import CAUSAL_RECORDS, find_runs, parse_run_dir, read_causal_records


def records(root: Path) -> pd.DataFrame:
    """One row per causal analysis under ``root``: env, buffer, fallback, path_to_R, episodes, seconds."""
    rows = []
    for run in find_runs(root):
        where = parse_run_dir(run)
        for r in read_causal_records(run / CAUSAL_RECORDS):
            strengths = r.get("tscf_strength") or {}
            rows.append({"env": where["env"], "buffer": where["buffer"], "fallback": r.get("fallback"),
                         "path_to_R": any(abs(v) > 0 for v in strengths.values()),
                         "episodes": r.get("n_episodes", 0),
                         "seconds": (r.get("timings") or {}).get("total_s", 0.0)})
    if not rows:
        raise ValueError(f"no run with a {CAUSAL_RECORDS} under {root}")
    return pd.DataFrame(rows)


def ess_fraction(df: pd.DataFrame) -> pd.Series:
    """ESS / pool size per episode row of a run's episodes.csv."""
    if "causal_ess" in df:
        return df["causal_ess"].astype(float)
    n = df["env_steps"].astype(float)
    return np.exp(df["causal_weight_entropy"].astype(float) * np.log(n)) / n


def ess_summary(root: Path) -> pd.DataFrame:
    """Per ERCI/PERCI run under ``root``: refreshes and its ESS / pool after the first refresh."""
    rows = []
    for run in find_runs(root):
        where = parse_run_dir(run)
        df = read_episodes(run)
        if "causal_weight_entropy" not in df and "causal_ess" not in df:
            continue
        after = df["causal_refreshes"] > 0
        ess = ess_fraction(df)[after]
        rows.append({"env": where["env"], "model": f"{where['algo']}-{where['buffer']}", "seed": where["seed"],
                     "refreshes": int(df["causal_refreshes"].iloc[-1]),
                     "ess_min": ess.min() if len(ess) else np.nan,
                     "ess_median": ess.median() if len(ess) else np.nan,
                     "ess_last": ess.iloc[-1] if len(ess) else np.nan})
    if not rows:
        raise ValueError(f"no ERCI/PERCI run with causal weights under {root}")
    return pd.DataFrame(rows).sort_values(["env", "model", "seed"])


def print_summary(root: Path) -> None:
    df = records(root)
    by_env = df.groupby("env").agg(analyses=("path_to_R", "size"), with_path=("path_to_R", "sum"),
                                   fallbacks=("fallback", lambda s: int(s.notna().sum())),
                                   episodes_median=("episodes", "median"), seconds=("seconds", "sum"))
    print(by_env.to_string())
    n, k = len(df), int(df.path_to_R.sum())
    print(f"\nall: {n} analyses, {k} ({100 * k / n:.0f} %) found a TSCF with a path to R, "
          f"{int(df.fallback.notna().sum())} fell back, {df.seconds.sum() / 60:.1f} min in total")
    reasons = Counter(str(f).split(":")[0] for f in df.fallback.dropna())
    for reason, count in reasons.most_common():
        print(f"  fallback {count:3d}x  {reason}")


def print_ess(root: Path) -> None:
    df = ess_summary(root)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    weighted = df.dropna(subset=["ess_min"])
    print(f"\n{len(weighted)} runs with at least one refresh: ESS/pool minimum over all "
          f"{weighted.ess_min.min():.3f}, median of the per-run minima {weighted.ess_min.median():.3f}, "
          f"runs whose minimum is below 0.30: {int((weighted.ess_min < 0.3).sum())}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.causal_stats", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["summary", "ess"], help="analyses per environment, or ESS per run")
    ap.add_argument("runs", type=Path, help="a tree of run directories")
    args = ap.parse_args(argv)
    if not args.runs.is_dir():
        ap.error(f"{args.runs}: no such directory")
    try:
        (print_summary if args.what == "summary" else print_ess)(args.runs)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from exc


if __name__ == "__main__":
    main()
