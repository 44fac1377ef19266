"""Compare erci's GFCI with Tetrad's GFci (tetrad-port) on random graphs with latent confounders.

Each graph: K factors F1..FK in a random DAG, an outcome R that is a sink (some factors
cause it), and hidden confounders: some between a factor and R, some between two
factors. Linear-Gaussian data (or binary factors with --binary, like the pipeline's
presence indicators) with the hidden variables left out. Both implementations get the
knowledge "R causes nothing". Reported, over the graphs:

- skeleton F1 of erci's adjacencies against Tetrad's;
- endpoint agreement: over the edges both PAGs have, the fraction of endpoint marks
  (two per edge) that are equal;
- edges at R identical: the fraction of graphs whose edges at R (with their marks)
  are the same in both PAGs;
- against the truth: among the truly confounded factor-R pairs without a direct edge,
  how often each implementation prints ``F <-> R``, and how often ``F --> R``.

Tetrad runs in its own interpreter, given on the command line (nothing is assumed about
where it lives):

    .venv/bin/python scripts/compare_tetrad.py --tetrad-python /path/to/tetrad/venv/bin/python \
        --graphs 100 --seed 0

``--impl FILE.py`` compares another implementation (a file defining ``gfci`` with
erci.causal.discovery.gfci's signature), e.g. an older erci/causal/discovery/gfci.py, on the same graphs.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from erci.causal.discovery.graph import ARROW, CIRCLE, TAIL

OUTCOME = "R"
_MARK_LEFT = {"<": ARROW, "o": CIRCLE, "-": TAIL}
_MARK_RIGHT = {">": ARROW, "o": CIRCLE, "-": TAIL}

# Runs inside Tetrad's interpreter: one process for all data sets.
_TETRAD_RUNNER = r"""
import json, sys
import pandas as pd
from tetrad_port import TetradPort
jobs = json.load(open(sys.argv[1]))
out = {}
for job in jobs:
    df = pd.read_csv(job["csv"]).astype("float64")
    o = job["outcome"]
    knowledge = {"forbiddirect": [(o, c) for c in df.columns if c != o]} if o else None
    res, _ = TetradPort().run_gfci(df, alpha=job["alpha"], penalty_discount=job["penalty_discount"],
                                   depth=-1, max_degree=-1, complete_rule_set=True,
                                   max_disc_path_length=-1, faithfulness_assumed=True,
                                   knowledge=knowledge)
    out[job["csv"]] = list(res["edges"])
json.dump(out, sys.stdout)
"""

Marks = dict[frozenset, dict[str, str]]
"""An edge {a, b} -> {a: mark at a, b: mark at b}."""


@dataclass
class Truth:
    data: pd.DataFrame
    directed: set[tuple[str, str]]          # observed -> observed edges
    confounded: set[frozenset]              # observed pairs with a hidden common parent


def random_graph(rng: np.random.Generator, k: int, n: int, binary: bool) -> Truth:
    """K factors in a random DAG, R a sink, 1-3 hidden F-R confounders and 0-2 hidden F-F ones."""
    names = [f"F{i + 1}" for i in range(k)]
    directed: set[tuple[str, str]] = set()
    for i in range(k):
        for j in range(i + 1, k):
            if rng.random() < 1.5 / k:
                directed.add((names[i], names[j]))
    for f in names:
        if rng.random() < 0.35:
            directed.add((f, OUTCOME))
    latents: list[tuple[str, str]] = []
    for f in rng.choice(names, size=int(rng.integers(1, 4)), replace=False):
        latents.append((str(f), OUTCOME))
    for _ in range(int(rng.integers(0, 3))):
        a, b = rng.choice(names, size=2, replace=False)
        latents.append((str(a), str(b)))
    hidden = rng.normal(size=(n, len(latents)))
    values: dict[str, np.ndarray] = {}

    def coef() -> float:
        return float(rng.choice([-1, 1]) * rng.uniform(0.5, 1.2))

    for v in [*names, OUTCOME]:
        x = rng.normal(size=n)
        for s, t in sorted(directed):  # sorted: set order varies between processes (string hashing)
            if t == v:
                x = x + coef() * values[s]
        for j, pair in enumerate(latents):
            if v in pair:
                x = x + coef() * hidden[:, j]
        if binary and v != OUTCOME:
            x = (x > np.median(x)).astype(float)
        values[v] = x
    return Truth(pd.DataFrame(values), directed, {frozenset(p) for p in latents})


def parse_tetrad_edge(text: str) -> tuple[frozenset, dict[str, str]]:
    a, mark, b = text.split()
    return frozenset((a, b)), {a: _MARK_LEFT[mark[0]], b: _MARK_RIGHT[mark[2]]}


def erci_marks(edges) -> Marks:
    return {frozenset((e.a, e.b)): {e.a: e.mark_a, e.b: e.mark_b} for e in edges}


def load_impl(path: str | None) -> Callable:
    if path is None:
        from erci.causal.discovery.gfci import gfci
        return gfci
    spec = importlib.util.spec_from_file_location("gfci_impl", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"error: --impl {path}: cannot load")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod.gfci


def run_tetrad(python: str, csvs: list[Path], alpha: float, penalty_discount: float) -> dict[str, Marks]:
    with tempfile.TemporaryDirectory() as tmp:
        jobs = Path(tmp) / "jobs.json"
        jobs.write_text(json.dumps([{"csv": str(c), "outcome": OUTCOME, "alpha": alpha,
                                     "penalty_discount": penalty_discount} for c in csvs]))
        runner = Path(tmp) / "runner.py"
        runner.write_text(_TETRAD_RUNNER)
        proc = subprocess.run([python, str(runner), str(jobs)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"error: Tetrad ({python}) failed:\n{proc.stderr[-2000:]}")
    raw = json.loads(proc.stdout)
    return {k: dict(parse_tetrad_edge(e) for e in v) for k, v in raw.items()}


def compare(ours: Marks, ref: Marks) -> dict[str, float]:
    both = set(ours) & set(ref)
    tp = len(both)
    precision = tp / len(ours) if ours else 1.0
    recall = tp / len(ref) if ref else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    agree = sum(ours[e][v] == ref[e][v] for e in both for v in e)
    at_r = {e: ours[e] for e in ours if OUTCOME in e} == {e: ref[e] for e in ref if OUTCOME in e}
    return {"f1": f1, "endpoints": 2 * len(both), "endpoints_agree": agree, "r_identical": float(at_r)}


def truth_at_r(marks: Marks, truth: Truth) -> tuple[int, int, int]:
    """(confounded F-R pairs without a direct edge, printed F <-> R, printed F --> R)."""
    n = bidir = directed = 0
    for pair in truth.confounded:
        if OUTCOME not in pair:
            continue
        (f,) = pair - {OUTCOME}
        if (f, OUTCOME) in truth.directed:
            continue
        n += 1
        m = marks.get(pair)
        if m and m[OUTCOME] == ARROW:
            bidir += m[f] == ARROW
            directed += m[f] == TAIL
    return n, bidir, directed


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tetrad-python", required=True, help="python of a venv with tetrad-port installed")
    ap.add_argument("--graphs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--factors", default="5,9", help="K drawn uniformly from this range (inclusive)")
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--binary", action="store_true", help="binary factors (like TSCF presence indicators)")
    ap.add_argument("--alpha", type=float, default=0.05)
    ap.add_argument("--penalty-discount", type=float, default=1.0)
    ap.add_argument("--impl", default=None, help="a .py file defining gfci() (default: erci.causal.discovery.gfci)")
    ap.add_argument("--show", type=int, default=0, help="print the PAGs of this many disagreeing graphs")
    args = ap.parse_args(argv)
    lo, hi = (int(x) for x in args.factors.split(","))
    gfci = load_impl(args.impl)
    rng = np.random.default_rng(args.seed)
    truths: list[Truth] = []
    with tempfile.TemporaryDirectory() as tmp:
        csvs = []
        for g in range(args.graphs):
            truth = random_graph(rng, int(rng.integers(lo, hi + 1)), args.samples, args.binary)
            truths.append(truth)
            csvs.append(Path(tmp) / f"g{g:04d}.csv")
            truth.data.to_csv(csvs[-1], index=False)
        ref = run_tetrad(args.tetrad_python, csvs, args.alpha, args.penalty_discount)
    rows, shown = [], 0
    tr = {"ours": np.zeros(3, int), "tetrad": np.zeros(3, int)}
    for csv, truth in zip(csvs, truths, strict=True):
        names = list(truth.data.columns)
        res = gfci(truth.data.to_numpy(), names, alpha=args.alpha, forbidden_parents_of=[OUTCOME],
                   penalty_discount=args.penalty_discount)
        ours = erci_marks(res.edges)
        theirs = ref[str(csv)]
        rows.append(compare(ours, theirs))
        tr["ours"] += truth_at_r(ours, truth)
        tr["tetrad"] += truth_at_r(theirs, truth)
        if shown < args.show and (rows[-1]["endpoints_agree"] < rows[-1]["endpoints"] or rows[-1]["f1"] < 1):
            shown += 1
            print(f"--- {csv.name}: ours | tetrad")
            for e in sorted(set(ours) | set(theirs), key=sorted):
                print(f"  {_fmt(e, ours)!s:14} | {_fmt(e, theirs)}")
    df = pd.DataFrame(rows)
    agree = df.endpoints_agree.sum() / max(df.endpoints.sum(), 1)
    print(f"graphs: {len(df)} (seed {args.seed}, K in [{lo}, {hi}], n = {args.samples}, "
          f"{'binary' if args.binary else 'Gaussian'} factors, alpha {args.alpha}, c {args.penalty_discount})")
    print(f"skeleton F1 (mean over graphs): {df.f1.mean():.3f}")
    print(f"endpoint agreement (pooled over shared edges): {agree:.3f}")
    print(f"edges at R identical: {df.r_identical.mean():.3f}")
    for who, (n, bidir, directed) in tr.items():
        print(f"truth, {who}: {n} hidden F-R confounders without a direct edge: "
              f"{bidir} printed F <-> R, {directed} printed F --> R")
    return 0


def _fmt(e: frozenset, marks: Marks) -> str:
    if e not in marks:
        return "."
    a, b = sorted(e)
    left = {ARROW: "<", CIRCLE: "o", TAIL: "-"}[marks[e][a]]
    right = {ARROW: ">", CIRCLE: "o", TAIL: "-"}[marks[e][b]]
    return f"{a} {left}-{right} {b}"


if __name__ == "__main__":
    sys.exit(main())
