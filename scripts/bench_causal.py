"""Cost of the causal module.

1. Time per refresh of each stage (TICC, DTW k-means, GFCI, strengths) for 50, 200 and
   1000 Reacher-v5 episodes. The episodes are real Reacher rollouts of a smooth
   exploratory policy (AR(1) actions with per-episode intents), so segment counts and
   returns look like a training run's. The first analysis in a process pays numba's JIT
   compilation; it is run once beforehand and reported separately.
2. Wall-time ratio of a TD3-ERCI run to a TD3-uniform run over the same steps in the
   quick profile (Reacher, temporary buffer 2000: five refreshes), each run a fresh
   ``python -m erci.train`` process as a user starts it, back to back, several
   repetitions; the median ratio is the figure of merit (goal <= 1.10).
3. TICC with ``causal.ticc_admm=vectorised`` (ours) against fast-ticc's own solver on the
   same episodes (one refresh's 600 transitions of Reacher-v5, 2-D actions, and
   Humanoid-v5, 17-D), in this process, order alternated; the labels must be equal.

    .venv/bin/python scripts/bench_causal.py [--sizes 50,200,1000] [--reps 3] [--skip-ratio] [--solvers ENVS]
    .venv/bin/python scripts/bench_causal.py --sizes "" --root /tmp/old-checkout   # ratio of another commit
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from erci.causal.pipeline import Episode, analyse_episodes
from erci.config import CausalConfig
from erci.run.layout import CAUSAL_RECORDS

ROOT = Path(__file__).resolve().parents[1]


def rollout_episodes(n: int, seed: int, env_id: str = "Reacher-v5",
                     max_transitions: int | None = None) -> list[Episode]:
    """Real rollouts of a smooth exploratory policy (AR(1) actions with per-episode
    intents that switch now and then): ``n`` episodes, or fewer once ``max_transitions``
    transitions are collected (a refresh's temporary buffer)."""
    import gymnasium as gym

    env = gym.make(env_id)
    dim = env.action_space.shape[0]
    low, high = env.action_space.low, env.action_space.high
    unit = bool(np.all(low == -1) and np.all(high == 1))
    rng = np.random.default_rng(seed)
    out, slot = [], 0
    for e in range(n):
        env.reset(seed=int(seed * 100_000 + e))
        a = np.zeros(dim)
        intent = rng.uniform(-1, 1, dim)
        acts, ret, done = [], 0.0, False
        while not done:
            if rng.random() < 0.08:
                intent = rng.uniform(-1, 1, dim)
            a = np.clip(0.8 * a + 0.2 * intent + 0.05 * rng.normal(size=dim), -1, 1)
            act = a if unit else low + (a + 1) / 2 * (high - low)  # policy in [-1, 1], env's own bounds
            _, r, term, trunc, _ = env.step(act.astype(np.float32))
            acts.append(a.copy())
            ret += float(r)
            done = term or trunc
        out.append(Episode(np.array(acts), ret, np.arange(slot, slot + len(acts))))
        slot += len(acts)
        if max_transitions is not None and slot >= max_transitions:
            break
    env.close()
    return out


def stage_times(sizes: list[int]) -> None:
    params = dataclasses.asdict(CausalConfig())
    warm = rollout_episodes(20, 99)
    t = time.perf_counter()
    analyse_episodes(warm, params, np.random.default_rng(0))
    print(f"first analysis in this process (numba JIT included): {time.perf_counter() - t:.1f} s\n")
    print(f"{'episodes':>8} {'segments':>8} {'TICC s':>8} {'DTW km s':>9} {'GFCI s':>8} {'strength s':>10} "
          f"{'total s':>8}  outcome")
    for n in sizes:
        eps = rollout_episodes(n, n)
        a = analyse_episodes(eps, params, np.random.default_rng(1))
        tm = a.record["timings"]
        nseg = round(a.record.get("segments_per_episode", 0) * n)
        outcome = a.record["fallback"] or f"{sum(1 for v in a.tscf_strength.values() if v)} TSCFs with a path to R"
        print(f"{n:>8} {nseg:>8} {tm.get('ticc_s', 0):>8.2f} {tm.get('dtw_kmeans_s', 0):>9.2f} "
              f"{tm.get('gfci_s', 0):>8.2f} {tm.get('strengths_s', 0):>10.3f} {tm['total_s']:>8.2f}  {outcome}")


def solver_times(env_ids: list[str], reps: int) -> None:
    """TICC (stage 1 with the default settings) on the same standardised episodes with our
    ADMM and with fast-ticc's own, alternating, in this process; labels must agree."""
    from erci.causal.tscf.segment import standardised, ticc_labels

    k = CausalConfig()
    warm = [e.actions for e in rollout_episodes(12, 99)]
    for solver in ("vectorised", "fast_ticc"):  # imports and numba's cache load stay out of the times
        ticc_labels(warm, k.ticc_window, k.ticc_clusters, k.ticc_sparsity, k.ticc_switch_cost, 5, admm=solver)
    print(f"{'env':>12} {'dim':>4} {'episodes':>8} {'steps':>6} {'ours s':>7} {'fast-ticc s':>11} {'ratio':>6}  labels")
    for env_id in env_ids:
        times: dict[str, list[float]] = {"vectorised": [], "fast_ticc": []}
        same = True
        for rep in range(reps):
            eps = rollout_episodes(200, 1000 + rep, env_id, max_transitions=600)  # one refresh's buffer
            series = standardised([e.actions for e in eps])  # as the pipeline feeds TICC
            stacked = np.concatenate(series)
            labels = {}
            for solver in (("vectorised", "fast_ticc") if rep % 2 == 0 else ("fast_ticc", "vectorised")):
                t = time.perf_counter()
                labels[solver] = ticc_labels(series, k.ticc_window, k.ticc_clusters, k.ticc_sparsity,
                                             k.ticc_switch_cost, k.ticc_max_iter, seed=rep, admm=solver)
                times[solver].append(time.perf_counter() - t)
            same &= all(np.array_equal(a, b) for a, b in zip(labels["vectorised"], labels["fast_ticc"], strict=True))
        ours, theirs = statistics.median(times["vectorised"]), statistics.median(times["fast_ticc"])
        print(f"{env_id:>12} {stacked.shape[1]:>4} {len(eps):>8} {len(stacked):>6} {ours:>7.2f} {theirs:>11.2f} "
              f"{theirs / ours:>6.1f}  {'equal' if same else 'DIFFER'}", flush=True)


def run_wall(buffer: str, seed: int, python: str, root: Path, threads: int | None = None) -> tuple[float, float, float]:
    """Wall time of one quick-profile training run in a fresh process, as a user runs it
    (imports, numba's cache load or JIT, every refresh), from the checkout at ``root``; its
    CPU time (user + system, less sensitive than wall time to other jobs on a shared
    machine); and the seconds its causal records say the analyses took (0 for uniform)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [python, "-m", "erci.train", "algo=td3", f"buffer={buffer}", "env=reacher", "profile=quick",
               f"seed={seed}", "logging.progress_bar=false", "profile.checkpoint_every=100000",
               f"results_dir={tmp}", f"hydra.run.dir={tmp}/hydra"]
        if threads is not None:
            cmd.append(f"torch_threads={threads}")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run(cmd, cwd=root, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        analysed = sum(json.loads(line)["timings"].get("total_s", 0.0)
                       for f in Path(tmp).rglob(CAUSAL_RECORDS) for line in f.read_text().splitlines())
        return wall, cpu, analysed


def ratio(reps: int, root: Path, threads: int | None = None) -> None:
    ratios, cpu_ratios = [], []
    walls: dict[str, list[float]] = {"uniform": [], "erci": []}
    for rep in range(reps):
        order = ("uniform", "erci") if rep % 2 == 0 else ("erci", "uniform")  # alternate: drift hits both
        res = {b: run_wall(b, rep, sys.executable, root, threads) for b in order}
        (tu, cu, _), (te, ce, analysed) = res["uniform"], res["erci"]
        walls["uniform"].append(tu)
        walls["erci"].append(te)
        ratios.append(te / tu)
        cpu_ratios.append(ce / cu)
        print(f"rep {rep}: uniform {tu:.1f} s, erci {te:.1f} s (of which causal analyses {analysed:.1f} s), "
              f"ratio {te / tu:.3f}; CPU time {cu:.1f} vs {ce:.1f} s, ratio {ce / cu:.3f}", flush=True)
    med_u, med_e = statistics.median(walls["uniform"]), statistics.median(walls["erci"])
    print(f"median TD3-ERCI / TD3-uniform wall time (quick profile, Reacher): {statistics.median(ratios):.3f} "
          f"(ratio of the median times: {med_e:.1f} / {med_u:.1f} s = {med_e / med_u:.3f}); "
          f"CPU time: {statistics.median(cpu_ratios):.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="50,200,1000")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--skip-ratio", action="store_true")
    ap.add_argument("--solvers", default="Reacher-v5,Humanoid-v5",
                    help="envs on which to time TICC with our ADMM vs fast-ticc's ('' to skip)")
    ap.add_argument("--threads", type=int, default=None,
                    help="torch_threads for the ratio's runs (default: the run's own default; the sweep uses 1)")
    ap.add_argument("--root", type=Path, default=ROOT,
                    help="checkout whose erci.train the ratio runs (e.g. a worktree of an older commit)")
    args = ap.parse_args()
    if args.sizes:
        stage_times([int(s) for s in args.sizes.split(",")])
    if args.solvers:
        print()
        solver_times(args.solvers.split(","), max(args.reps, 3))
    if not args.skip_ratio:
        print()
        ratio(args.reps, args.root, args.threads)


if __name__ == "__main__":
    main()
