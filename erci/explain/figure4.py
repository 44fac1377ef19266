"""The overtaking study (paper RQ1, Figures 3 and 4), rebuilt in highway-env.

    python -m erci.explain.figure4 [--n 300] [--seed 0] [--out results/figures/overtaking]

Generates the instances, runs the project's causal module on them and writes:
figure4a_trajectory.png (a representative trajectory coloured by TSCF), figure4b_pag_dag.png
(the PAG with endpoint marks beside the resolved DAG with strengths), figure3_resolution.png
(the PAG beside the DAG with the rule that resolved each edge), explanation.md (a generated
reading of the analysis) and analysis.json (the full analysis record), plus PDFs.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time
from pathlib import Path

from erci.explain.overtaking import generate
from erci.explain.overtaking_report import draw_graphs, write_study


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results/figures/overtaking"))
    ap.add_argument("--from-record", type=Path, default=None, metavar="ANALYSIS_JSON",
                    help="only redraw Figures 3 and 4b from a saved analysis.json (no generation, no analysis)")
    args = ap.parse_args()
    if args.from_record is not None:
        if not args.from_record.is_file():
            print(f"error: {args.from_record}: no such file", file=sys.stderr)
            return 2
        draw_graphs(json.loads(args.from_record.read_text()), args.out)
        print(f"Figures 3 and 4b redrawn from {args.from_record} into {args.out}")
        return 0
    t0 = time.perf_counter()
    print(f"generating {args.n} overtaking instances in highway-env ...", flush=True)
    inst = generate(args.n, args.seed)
    kinds = collections.Counter(i.kind for i in inst)
    print(f"  {dict(kinds)} in {time.perf_counter() - t0:.0f} s; running the causal module ...", flush=True)
    try:
        write_study(inst, args.out, args.seed)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print((args.out / "explanation.md").read_text())
    print(f"written to {args.out} in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
