"""cProfile of highway-env steps, to find where a step's time goes.

For one of the study's highway environments (as the training loop builds it,
erci.envs.make_env, with or without the exact speed-ups), random actions from a fixed
seed, episodes reset as they end; prints the functions with the most cumulative and the
most own ("tottime") time. Proportions are what to read: cProfile's per-call overhead
inflates small functions, and on a loaded machine absolute times are noise.

    .venv/bin/python scripts/profile_highway.py [--env highway] [--steps 200] [--library] [--top 40]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import numpy as np
from bench_highway_step import ENVS, _cfg


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="highway", choices=list(ENVS))
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--library", action="store_true", help="the library's own code (exact_speedups=False)")
    ap.add_argument("--top", type=int, default=40)
    ap.add_argument("--dump", help="write the raw profile here too (for snakeviz, pstats)")
    args = ap.parse_args()

    from erci.envs import make_env

    env = make_env(_cfg(ENVS[args.env]).env, exact_speedups=not args.library)
    rng = np.random.default_rng(args.seed)
    env.reset(seed=args.seed)
    prof = cProfile.Profile()
    episodes = 0
    prof.enable()
    for _ in range(args.steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        if terminated or truncated:
            episodes += 1
            env.reset(seed=args.seed + episodes)
    prof.disable()
    env.close()
    if args.dump:
        prof.dump_stats(args.dump)
    print(f"{args.env}, {args.steps} steps ({episodes} episodes ended), "
          f"{'library' if args.library else 'exact speed-ups'}")
    stats = pstats.Stats(prof)
    stats.sort_stats("cumulative").print_stats(args.top)
    stats.sort_stats("tottime").print_stats(args.top)


if __name__ == "__main__":
    main()
