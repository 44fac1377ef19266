"""Where a sweep's time went: summed per-run wall time (core time) by replay variant and
environment, from the runs' summary.json files; with two run trees, their ratio.

    .venv/bin/python scripts/sweep_time.py results/reference/raw/quick [OTHER_RUNS_DIR]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from erci.run.layout import SUMMARY, find_runs, is_finished, parse_run_dir


def run_times(root: Path) -> pd.DataFrame:
    """One row per finished run: env, algo, buffer, seed, wall_time (s, training loop)."""
    rows = [{**parse_run_dir(d), "wall_time": float(json.loads((d / SUMMARY).read_text())["wall_time"])}
            for d in find_runs(root) if is_finished(d)]
    if not rows:
        raise SystemExit(f"error: no finished run (summary.json) under {root}")
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path)
    ap.add_argument("other", type=Path, nargs="?")
    args = ap.parse_args()
    trees = [args.runs] + ([args.other] if args.other else [])
    tables = []
    for root in trees:
        df = run_times(root)
        print(f"{root}: {len(df)} runs, {df.wall_time.sum() / 60:.1f} min of core time")
        tables.append(df.pivot_table(index="env", columns="buffer", values="wall_time", aggfunc="sum") / 60)
    for root, t in zip(trees, tables, strict=True):
        print(f"\nminutes by env and buffer, {root}:\n{t.round(2).to_string()}")
    if len(tables) == 2:
        print(f"\n{trees[1]} / {trees[0]}, by env and buffer:\n{(tables[1] / tables[0]).round(2).to_string()}")
        print(f"\ntotal: {tables[1].to_numpy().sum() / tables[0].to_numpy().sum():.2f}")


if __name__ == "__main__":
    main()
