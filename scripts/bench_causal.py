"""Cost of the causal module.

1. Time per refresh of each stage (TICC, DTW k-means, GFCI, strengths) for 50, 200 and
   1000 Reacher-v5 episodes. The episodes are real Reacher rollouts of a smooth
   exploratory policy (AR(1) actions with per-episode intents), so segment counts and
   returns look like a training run's. The first analysis in a process pays numba's JIT
   compilation; it is run once beforehand and reported separately.
2. Wall-time ratio of a TD3-ERCI run to a TD3-uniform run over the same steps in the
   quick profile (Reacher, 200 episodes, temporary buffer 2000: five refreshes), back to
   back, several repetitions; the median ratio is the figure of merit (goal <= 1.10).

    .venv/bin/python scripts/bench_causal.py [--sizes 50,200,1000] [--reps 3] [--skip-ratio]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from erci.causal.pipeline import Episode, analyse_episodes  # noqa: E402
from erci.config import CausalConfig  # noqa: E402


def reacher_episodes(n: int, seed: int) -> list[Episode]:
    import gymnasium as gym

    env = gym.make("Reacher-v5")
    rng = np.random.default_rng(seed)
    out, slot = [], 0
    for e in range(n):
        env.reset(seed=int(seed * 100_000 + e))
        a = np.zeros(2)
        intent = rng.uniform(-1, 1, 2)
        acts, ret, done = [], 0.0, False
        while not done:
            if rng.random() < 0.08:
                intent = rng.uniform(-1, 1, 2)
            a = np.clip(0.8 * a + 0.2 * intent + 0.05 * rng.normal(size=2), -1, 1)
            _, r, term, trunc, _ = env.step(a.astype(np.float32))
            acts.append(a.copy())
            ret += float(r)
            done = term or trunc
        out.append(Episode(np.array(acts), ret, np.arange(slot, slot + len(acts))))
        slot += len(acts)
    return out


def stage_times(sizes: list[int]) -> None:
    params = dataclasses.asdict(CausalConfig())
    warm = reacher_episodes(20, 99)
    t = time.perf_counter()
    analyse_episodes(warm, params, np.random.default_rng(0))
    print(f"first analysis in this process (numba JIT included): {time.perf_counter() - t:.1f} s\n")
    print(f"{'episodes':>8} {'segments':>8} {'TICC s':>8} {'DTW km s':>9} {'GFCI s':>8} {'strength s':>10} "
          f"{'total s':>8}  outcome")
    for n in sizes:
        eps = reacher_episodes(n, n)
        a = analyse_episodes(eps, params, np.random.default_rng(1))
        tm = a.record["timings"]
        nseg = round(a.record.get("segments_per_episode", 0) * n)
        outcome = a.record["fallback"] or f"{sum(1 for v in a.tscf_strength.values() if v)} TSCFs with a path to R"
        print(f"{n:>8} {nseg:>8} {tm.get('ticc_s', 0):>8.2f} {tm.get('dtw_kmeans_s', 0):>9.2f} "
              f"{tm.get('gfci_s', 0):>8.2f} {tm.get('strengths_s', 0):>10.3f} {tm['total_s']:>8.2f}  {outcome}")


def run_wall(buffer: str, seed: int) -> float:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from erci.config import load_config
    from erci.train import train

    GlobalHydra.instance().clear()
    with tempfile.TemporaryDirectory() as tmp, initialize_config_dir(config_dir=str(ROOT / "conf"),
                                                                      version_base="1.3"):
        cfg = load_config(compose(config_name="config", overrides=[
            "algo=td3", f"buffer={buffer}", "env=reacher", "profile=quick", f"seed={seed}",
            "logging.progress_bar=false", "profile.checkpoint_every=100000", f"results_dir={tmp}"]))
        t = time.perf_counter()
        train(cfg)
        return time.perf_counter() - t


def ratio(reps: int) -> None:
    ratios = []
    for rep in range(reps):
        tu = run_wall("uniform", rep)
        te = run_wall("erci", rep)
        ratios.append(te / tu)
        print(f"rep {rep}: uniform {tu:.1f} s, erci {te:.1f} s, ratio {te / tu:.3f}", flush=True)
    print(f"median TD3-ERCI / TD3-uniform wall time (quick profile, Reacher): {statistics.median(ratios):.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="50,200,1000")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--skip-ratio", action="store_true")
    args = ap.parse_args()
    stage_times([int(s) for s in args.sizes.split(",")])
    if not args.skip_ratio:
        print()
        ratio(args.reps)


if __name__ == "__main__":
    main()
