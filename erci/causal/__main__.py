"""Command-line face of the causal module, for a researcher's own data.

    python -m erci.causal gfci FILE.csv [--outcome R] [--alpha A] [--penalty-discount C] [--order A,B,...]
    python -m erci.causal effects FILE.csv --outcome R [--alpha A] [--penalty-discount C] [--order A,B,...]

FILE.csv: a header of variable names and numeric columns. Its column order, left to
right, is the temporal order (used to orient o-o edges) unless --order says otherwise.
``gfci`` prints one PAG edge per line (``A o-> B``, ``A --> B``, ``A <-> B``, ``A o-o B``,
``A --- B``); with ``--outcome R`` it applies the knowledge the training pipeline uses
(R causes nothing). ``effects`` prints the resolved DAG's edges with their strengths,
then ``tau(F -> R) = value`` for every other column.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from erci.causal.discovery.pag import precedence_from_order
from erci.causal.table import analyse_table, outcome_pag


def _load(path: str, order: str | None) -> tuple[pd.DataFrame, list[str]]:
    p = Path(path)
    if not p.exists():
        raise SystemExit(f"error: {path}: no such file")
    try:
        df = pd.read_csv(p)
    except Exception as exc:
        raise SystemExit(f"error: {path}: cannot read CSV: {exc}") from None
    bad = [c for c in df.columns if not pd.api.types.is_numeric_dtype(df[c])]
    if bad:
        raise SystemExit(f"error: {path}: non-numeric column(s): {', '.join(map(str, bad))}")
    if df.isna().any().any():
        raise SystemExit(f"error: {path}: missing values in column(s): "
                         f"{', '.join(df.columns[df.isna().any()].astype(str))}")
    if len(df) < 10:
        raise SystemExit(f"error: {path}: only {len(df)} rows; causal discovery needs more data")
    names = [str(c) for c in df.columns]
    if order:
        wanted = [s.strip() for s in order.split(",")]
        unknown = sorted(set(wanted) - set(names))
        if unknown or sorted(wanted) != sorted(names):
            raise SystemExit(f"error: --order must name every column exactly once "
                             f"(unknown: {unknown}, columns: {names})")
        names = wanted
    const = [c for c in names if np.ptp(df[c].to_numpy(dtype=float)) == 0]
    if const:
        raise SystemExit(f"error: {path}: constant column(s) carry no information: {', '.join(const)}")
    return df[names], names


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.causal", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("gfci", "effects"):
        sp = sub.add_parser(name)
        sp.add_argument("file")
        sp.add_argument("--alpha", type=float, default=0.05, help="Fisher-z test level (default 0.05)")
        sp.add_argument("--order", default=None, help="temporal order, comma-separated (default: columns)")
        sp.add_argument("--penalty-discount", type=float, default=1.0,
                        help="BIC penalty c (c k ln n, Tetrad's penalty discount; default 1.0)")
        sp.add_argument("--outcome", required=name == "effects", default=None,
                        help="the outcome column: it causes nothing" + ("" if name == "effects" else
                                                                       " (default: no knowledge)"))
    args = ap.parse_args(argv)
    if not 0 < args.alpha < 1:
        raise SystemExit("error: --alpha must lie in (0, 1)")
    if not args.penalty_discount > 0:
        raise SystemExit("error: --penalty-discount must be positive")
    df, names = _load(args.file, args.order)
    if args.outcome is not None and args.outcome not in names:
        raise SystemExit(f"error: --outcome {args.outcome!r} is not a column of {args.file} ({names})")
    if args.cmd == "gfci":
        result = outcome_pag(df.to_numpy(dtype=float), names, args.outcome, alpha=args.alpha,
                             penalty_discount=args.penalty_discount)
        for e in result.edges:
            print(e)
        return 0
    columns = {n: df[n].to_numpy(dtype=float) for n in names}
    res = analyse_table(columns, args.outcome, precedence_from_order(names), names, alpha=args.alpha,
                        penalty_discount=args.penalty_discount)
    for e in res.dag:
        print(f"{e.source} --> {e.target}  strength = {e.strength:.4f}  ({e.rule})")
    for e in res.latent:
        print(f"{e}  (latent confounder: no strength)")
    for e in res.dropped_for_cycles:
        print(f"dropped to break a cycle: {e.source} --> {e.target} ({e.strength:.4f})")
    for n in names:
        if n != args.outcome:
            print(f"tau({n} -> {args.outcome}) = {res.total[n]:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
