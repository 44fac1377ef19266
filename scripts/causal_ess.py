"""How many transitions the causal half of ERCI/PERCI's batches really draws from: the
effective sample size exp(H) of the causal weight distribution, as a fraction of the pool,
per run (after its first refresh: minimum, median and last episode), from episodes.csv.

    .venv/bin/python scripts/causal_ess.py results/reference/raw/quick

Runs written before ``causal_ess`` was logged get it from ``causal_weight_entropy``
(entropy / log N) and the pool size (env_steps; no run here fills its 10^6 capacity).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from erci.analysis.runs import find_runs, parse_run_dir  # noqa: E402


def ess_fraction(df: pd.DataFrame) -> pd.Series:
    """ESS / pool size per episode row."""
    if "causal_ess" in df:
        return df["causal_ess"].astype(float)
    n = df["env_steps"].astype(float)
    return np.exp(df["causal_weight_entropy"].astype(float) * np.log(n)) / n


def summary(root: Path) -> pd.DataFrame:
    rows = []
    for run in find_runs(root):
        where = parse_run_dir(run)
        df = pd.read_csv(run / "episodes.csv")
        if "causal_weight_entropy" not in df:
            continue
        after = df["causal_refreshes"] > 0
        ess = ess_fraction(df)[after]
        rows.append({"env": where["env"], "model": f"{where['algo']}-{where['buffer']}", "seed": where["seed"],
                     "refreshes": int(df["causal_refreshes"].iloc[-1]),
                     "ess_min": ess.min() if len(ess) else np.nan,
                     "ess_median": ess.median() if len(ess) else np.nan,
                     "ess_last": ess.iloc[-1] if len(ess) else np.nan})
    if not rows:
        raise SystemExit(f"error: no ERCI/PERCI run with causal weights under {root}")
    return pd.DataFrame(rows).sort_values(["env", "model", "seed"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path)
    args = ap.parse_args()
    df = summary(args.runs)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    weighted = df.dropna(subset=["ess_min"])
    print(f"\n{len(weighted)} runs with at least one refresh: ESS/pool minimum over all "
          f"{weighted.ess_min.min():.3f}, median of the per-run minima {weighted.ess_min.median():.3f}, "
          f"runs whose minimum is below 0.30: {int((weighted.ess_min < 0.3).sum())}")


if __name__ == "__main__":
    main()
