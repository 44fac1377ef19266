"""How often the verdict's rule decides a claim when the two arms are one process: the
share of null outcomes called "reproduced" (CI of P(A > B) wholly above 0.5) or
"contradicted" (wholly below), at a given seed count per arm.

P(A > B) and its stratified bootstrap depend on the runs' scores only through their ranks,
so under the null (both arms i.i.d. from one continuous distribution) every interleaving
of the two arms' ranks is equally likely, whatever the distribution. With one environment
and at most ``--exact-max`` interleavings the rate is therefore exact: each of the
C(n_a + n_b, n_a) interleavings is run through erci.analysis.verdict's own interval once.
Otherwise (several environments, ``--envs K``, or more seeds) it is a Monte Carlo estimate
over ``--trials`` draws of one uniformly random interleaving per environment.

    .venv/bin/python scripts/rule_null_rate.py              # 5 vs 5 seeds, one environment
    .venv/bin/python scripts/rule_null_rate.py --seeds 10 10
    .venv/bin/python scripts/rule_null_rate.py --envs 3 --trials 2000
"""

from __future__ import annotations

import argparse
import itertools
import math

import numpy as np

from erci.analysis.verdict import DEFAULT_REPS, OUTCOMES, outcome, stratified_poi


def split(n_a: int, n_b: int, pick: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ranks 0..n_a+n_b-1 split into A's (positions ``pick``) and B's (the rest)."""
    ranks = np.arange(n_a + n_b, dtype=float)
    mask = np.zeros(n_a + n_b, bool)
    mask[pick] = True
    return ranks[mask], ranks[~mask]


def interleavings(n_a: int, n_b: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every way the ranks 0..n_a+n_b-1 split into n_a for A and n_b for B."""
    return [split(n_a, n_b, np.array(p)) for p in itertools.combinations(range(n_a + n_b), n_a)]


def decide(a: list[np.ndarray], b: list[np.ndarray], reps: int, seed: int) -> str:
    """The rule's outcome for one claim (environments a[j], b[j])."""
    _, lo, hi = stratified_poi(a, b, np.random.default_rng(seed), reps)
    return outcome(lo, hi, True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs=2, default=(5, 5), metavar=("N_A", "N_B"),
                    help="seeds per arm (default: 5 5)")
    ap.add_argument("--envs", type=int, default=1, help="environments per claim (default 1: exact)")
    ap.add_argument("--trials", type=int, default=2000, help="Monte Carlo draws where not exact")
    ap.add_argument("--exact-max", type=int, default=5000,
                    help="enumerate every interleaving (one environment) up to this many (default 5000)")
    ap.add_argument("--reps", type=int, default=DEFAULT_REPS, help="bootstrap draws (the verdict's default)")
    args = ap.parse_args(argv)
    n_a, n_b = args.seeds
    if min(n_a, n_b) < 1 or args.envs < 1 or args.trials < 1 or args.reps < 1:
        ap.error("--seeds, --envs, --trials and --reps must be positive")
    total = math.comb(n_a + n_b, n_a)
    if args.envs == 1 and total <= args.exact_max:
        claims = [([a], [b]) for a, b in interleavings(n_a, n_b)]
        how = f"exact over all {total} interleavings"
    else:
        rng = np.random.default_rng(0)
        claims = []
        for _ in range(args.trials):
            envs = [split(n_a, n_b, rng.choice(n_a + n_b, n_a, replace=False)) for _ in range(args.envs)]
            claims.append(([a for a, _ in envs], [b for _, b in envs]))
        how = f"Monte Carlo over {args.trials} draws (standard error up to {0.5 / math.sqrt(args.trials):.4f})"
    counts = dict.fromkeys(OUTCOMES, 0)
    for k, (a, b) in enumerate(claims):
        counts[decide(a, b, args.reps, seed=k)] += 1
    print(f"the verdict's rule under the null: {n_a} vs {n_b} seeds per arm, {args.envs} environment(s), "
          f"{args.reps} bootstrap draws; {how}")
    for name in OUTCOMES:
        print(f"  {name}: {counts[name] / len(claims):.4f} ({counts[name]} of {len(claims)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
