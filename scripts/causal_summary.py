"""What the causal module did across a sweep: per environment, how many analyses ran, how
many fell back (and why), how many found at least one TSCF with a directed path to the
return, and the time they took; read from every run's causal_records.jsonl.

    .venv/bin/python scripts/causal_summary.py results/reference/raw/quick
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from erci.analysis.runs import find_runs, parse_run_dir  # noqa: E402


def records(root: Path) -> pd.DataFrame:
    rows = []
    for run in find_runs(root):
        f = run / "causal_records.jsonl"
        if not f.exists():
            continue
        where = parse_run_dir(run)
        for n, line in enumerate(f.read_text().splitlines(), 1):
            try:
                r = json.loads(line)
            except json.JSONDecodeError as exc:
                raise SystemExit(f"error: {f}:{n}: not a JSON record ({exc})") from exc
            strengths = r.get("tscf_strength") or {}
            rows.append({"env": where["env"], "buffer": where["buffer"], "fallback": r.get("fallback"),
                         "path_to_R": any(abs(v) > 0 for v in strengths.values()),
                         "episodes": r.get("n_episodes", 0),
                         "seconds": (r.get("timings") or {}).get("total_s", 0.0)})
    if not rows:
        raise SystemExit(f"error: no run with a causal_records.jsonl under {root}")
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path)
    args = ap.parse_args()
    df = records(args.runs)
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


if __name__ == "__main__":
    main()
