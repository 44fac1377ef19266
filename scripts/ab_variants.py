"""A/B check of a refactor: train every replay variant and reading briefly, then compare
two such result trees episode for episode.

    python scripts/ab_variants.py run --results /tmp/ab_before      # from a snapshot of the old commit
    python scripts/ab_variants.py run --results /tmp/ab_after       # from the new tree
    python scripts/ab_variants.py compare /tmp/ab_before /tmp/ab_after

Each cell is a short Pendulum run (``profile=demo`` cut to 40 episodes, an analysis every
10), so ERCI and PERCI refresh their causal weights from real analyses. ``compare`` exits 1
unless every episodes.csv is equal in every column but ``wall_time`` and every causal
record is equal but its timings. Run both sides on one CPU type (docs/reproducibility.md).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

BASE = ["env=pendulum", "profile=demo", "profile.episodes=40", "buffer.temp_capacity=2000",
        "logging.progress_bar=false"]
# (name, overrides): every sampler, every control, every reading of the paper's open steps
VARIANTS: list[tuple[str, list[str]]] = [
    ("td3-uniform", ["algo=td3", "buffer=uniform"]),
    ("ddpg-per", ["algo=ddpg", "buffer=per"]),
    ("td3-erci", ["algo=td3", "buffer=erci"]),
    ("td3-perci", ["algo=td3", "buffer=perci"]),
    ("erci-placebo", ["algo=td3", "buffer=erci", "buffer.strengths=shuffled"]),
    ("erci-flat", ["algo=td3", "buffer=erci", "buffer.strengths=zero"]),
    ("erci-warmup", ["algo=td3", "buffer=erci", "buffer.strengths=warmup"]),
    ("erci-literal", ["algo=td3", "buffer=erci", "buffer.strength_scale=none"]),
    ("erci-refresh-scope", ["algo=td3", "buffer=erci", "buffer.weight_scope=refresh"]),
    ("erci-iid", ["algo=td3", "buffer=erci", "buffer.stratified=false", "buffer.importance_sampling=true"]),
    ("erci-no-warmup", ["algo=td3", "buffer=erci", "buffer.analyse_warmup=false"]),
    ("perci-dilute", ["algo=td3", "buffer=perci", "buffer.perci_mix=dilute", "buffer.signed_strength=true"]),
]
TIMINGS = ("wall_s", "timings")  # the analysis's clock times, different every run


def run(results: Path) -> int:
    """Train every variant under ``results/<name>`` (a finished one is skipped by erci.train)."""
    for i, (name, overrides) in enumerate(VARIANTS, 1):
        print(f"[{i}/{len(VARIANTS)}] {name}", flush=True)
        cmd = [sys.executable, "-m", "erci.train", *BASE, *overrides, f"run_dir={results / name}",
               f"results_dir={results}", f"hydra.run.dir={results / '.hydra' / name}"]
        if subprocess.run(cmd).returncode != 0:
            print(f"error: {name} failed: {' '.join(cmd)}", file=sys.stderr)
            return 1
    return 0


def _records(path: Path) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        r = json.loads(line)
        for k in TIMINGS:
            r.pop(k, None)
        out.append(r)
    return out


def compare(a: Path, b: Path) -> int:
    """Print one line per variant; 1 if any differs."""
    bad = 0
    for name, _ in VARIANTS:
        ea, eb = a / name / "episodes.csv", b / name / "episodes.csv"
        if not ea.exists() or not eb.exists():
            print(f"{name}: missing ({ea if not ea.exists() else eb})")
            bad += 1
            continue
        da = pd.read_csv(ea).drop(columns="wall_time")
        db = pd.read_csv(eb).drop(columns="wall_time")
        same = list(da.columns) == list(db.columns) and da.equals(db)
        if len(da) != len(db):
            print(f"{name}: {len(da)} against {len(db)} episodes (one side unfinished?)")
        recs = _records(a / name / "causal_records.jsonl") == _records(b / name / "causal_records.jsonl")
        n_rec = len(_records(a / name / "causal_records.jsonl"))
        print(f"{name}: episodes.csv {'identical' if same else 'DIFFERS'} ({len(da)} rows, {da.shape[1]} columns); "
              f"causal records {'identical' if recs else 'DIFFER'} ({n_rec})")
        bad += (not same) + (not recs)
    print("A/B: identical" if bad == 0 else f"A/B: {bad} difference(s)")
    return int(bad > 0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="train every variant")
    r.add_argument("--results", type=Path, required=True)
    c = sub.add_parser("compare", help="compare two result trees")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = ap.parse_args(argv)
    return run(args.results.absolute()) if args.cmd == "run" else compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
