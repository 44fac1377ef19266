"""What stepping highway-env in a worker process (env.async_step) buys on this machine.

TD3 on highway-fast-v0 (the quick profile's highway), one gradient step per env step.
Sequential: env step, then the update. env.async_step=true: the worker computes the step
while this process runs the update (the result is the same run; tests/test_async_step.py).
Each configuration is a fresh ``python -m erci.train`` process; the time is the whole
process (imports, the worker's start, training), as a user waits for it:

1. one run alone (a laptop with a spare core), torch with 1 and with 2 threads;
2. two runs at once, one torch thread each (the Table 1 sweep with JOBS=2 on 2 cores).

    .venv/bin/python scripts/bench_collect.py [--episodes 60] [--reps 2] [--only 0|1|2]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def command(tmp: str, seed: int, episodes: int, threads: int, async_step: bool) -> list[str]:
    return [sys.executable, "-m", "erci.train", "env=highway", "algo=td3", "buffer=uniform", "profile=quick",
            f"profile.episodes={episodes}", "env.learning_starts=100", f"torch_threads={threads}",
            f"env.async_step={str(async_step).lower()}", f"seed={seed}", "logging.progress_bar=false",
            "profile.checkpoint_every=100000", f"results_dir={tmp}", f"hydra.run.dir={tmp}/hydra"]


def steps_of(tmp: str) -> tuple[int, float]:
    """Env steps of all runs, and their summed in-loop steps/s (episodes.csv wall_time)."""
    import pandas as pd

    from erci.run.layout import EPISODES

    last = [pd.read_csv(f).iloc[-1] for f in Path(tmp).rglob(EPISODES)]
    return int(sum(r["env_steps"] for r in last)), float(sum(r["env_steps"] / r["wall_time"] for r in last))


def timed(n_parallel: int, seed: int, episodes: int, threads: int, async_step: bool) -> tuple[float, float]:
    """Env steps per second over ``n_parallel`` runs started together: of the whole
    processes' wall time, and inside the training loop (without start-up)."""
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        procs = [subprocess.Popen(command(f"{tmp}/{i}", seed + i, episodes, threads, async_step), cwd=ROOT,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for i in range(n_parallel)]
        for p in procs:
            _, err = p.communicate()
            if p.returncode:
                raise RuntimeError(err.decode()[-2000:])
        wall = time.perf_counter() - t
        steps, in_loop = steps_of(tmp)
        return steps / wall, in_loop


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=60, help="the quick profile's highway budget")
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--only", type=int, default=None, help="run one case (0, 1, 2) only")
    args = ap.parse_args()
    cases = [("one run, 1 torch thread", 1, 1), ("one run, 2 torch threads", 1, 2),
             ("two runs at once, 1 thread each", 2, 1)]
    for label, n, threads in cases if args.only is None else [cases[args.only]]:
        res: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
        for rep in range(args.reps):
            for a in (False, True):  # back to back, alternating
                res[a].append(timed(n, rep * 10, args.episodes, threads, a))
            (s_all, s_loop), (a_all, a_loop) = res[False][-1], res[True][-1]
            print(f"  {label}, rep {rep}: env steps/s sequential {s_all:.1f} (in loop {s_loop:.1f}), "
                  f"async {a_all:.1f} (in loop {a_loop:.1f})", flush=True)
        med = {a: [statistics.median(x[i] for x in res[a]) for i in (0, 1)] for a in res}
        print(f"{label}: medians, env steps/s of the whole process: sequential {med[False][0]:.1f}, async "
              f"{med[True][0]:.1f} (ratio {med[True][0] / med[False][0]:.2f}); in the training loop: "
              f"{med[False][1]:.1f} vs {med[True][1]:.1f} (ratio {med[True][1] / med[False][1]:.2f})", flush=True)


if __name__ == "__main__":
    main()
