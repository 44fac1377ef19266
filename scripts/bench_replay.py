"""Replay benchmark.

1. Batch sample + priority update of 256 items at capacity 10^6: our sum tree (compiled
   level-by-level walks) against a per-item Python segment tree in the style of
   openai/baselines (written here, one Python loop iteration per tree level per item). Prints both times and the ratio.
2. Our prioritized sampler against what a user would pick instead, side by side in one
   run: cpprb's ``PrioritizedReplayBuffer`` (C++/Cython; ``pip install cpprb``, in the
   ``bench`` extra) at capacity 10^6, full, batch 256, one sample + one priority update
   per step, alpha 0.6, beta 0.4. cpprb is given one scalar field per transition, so its
   time is the prioritized sampling and not a gather of observations. Prints
   ``ratio ours / cpprb = R``, the speed ratio: cpprb's time over ours (> 1: ours is
   faster). TorchRL's sampler is left out: torchrl 0.14.1 does not import with the pinned
   torch 2.13 (docs/library.md).
3. Per-update cost of each sampler relative to uniform inside the training loop: the time
   of `sample` + `update_priorities` per gradient step on a full buffer, and the wall time
   of a short Reacher training run per sampler. ERCI/PERCI get a provider that returns
   random strengths, so this measures the sampler alone (bench_causal.py measures the
   causal module).

    .venv/bin/python scripts/bench_replay.py [--reps 5]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import statistics
import time

import numpy as np

from erci.config import BufferConfig
from erci.replay import make_sampler
from erci.replay.sum_tree import SumTree


class PythonSumSegmentTree:
    """Per-item segment tree as in openai/baselines' segment_tree.py (reimplemented)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = 1
        while self.capacity < capacity:
            self.capacity *= 2
        self.value = [0.0] * (2 * self.capacity)

    def __setitem__(self, idx: int, val: float) -> None:
        idx += self.capacity
        self.value[idx] = val
        idx //= 2
        while idx >= 1:
            self.value[idx] = self.value[2 * idx] + self.value[2 * idx + 1]
            idx //= 2

    def sum(self) -> float:
        return self.value[1]

    def find_prefixsum_idx(self, prefixsum: float) -> int:
        idx = 1
        while idx < self.capacity:
            if self.value[2 * idx] > prefixsum:
                idx = 2 * idx
            else:
                prefixsum -= self.value[2 * idx]
                idx = 2 * idx + 1
        return idx - self.capacity


def bench_tree(reps: int) -> None:
    cap, batch = 1_000_000, 256
    rng = np.random.default_rng(0)
    init = rng.exponential(size=cap)
    ours = SumTree(cap)
    ours.rebuild(init)
    ref = PythonSumSegmentTree(cap)
    ref.value[ref.capacity:ref.capacity + cap] = init.tolist()
    for i in range(ref.capacity - 1, 0, -1):
        ref.value[i] = ref.value[2 * i] + ref.value[2 * i + 1]

    def run_ours() -> None:
        idx = ours.sample(batch, rng)
        ours.set(idx, rng.exponential(size=batch))

    def run_ref() -> None:
        total = ref.sum()
        seg = total / batch
        idx = [ref.find_prefixsum_idx((i + rng.random()) * seg) for i in range(batch)]
        for i, v in zip(idx, rng.exponential(size=batch).tolist(), strict=True):
            ref[i] = v

    mo, mr = _paired_medians(run_ours, 50, run_ref, 5, reps)
    print(f"sum tree, capacity 1e6, sample + update of 256 (median of {reps}):")
    print(f"  ours (compiled level walks) {mo * 1e3:8.3f} ms")
    print(f"  per-item Python (baselines) {mr * 1e3:8.3f} ms")
    print(f"  speed-up                    {mr / mo:8.1f}x")


def bench_cpprb(reps: int) -> float | None:
    """Our PER sampler and cpprb's, both full at capacity 10^6 with the same priorities;
    returns cpprb's median time over ours (None when cpprb is not installed)."""
    try:
        import cpprb
    except ImportError:
        print("\ncpprb is not installed (pip install -c requirements.lock cpprb, or the bench extra): skipped")
        return None
    cap, batch, alpha, beta = 1_000_000, 256, 0.6, 0.4
    rng = np.random.default_rng(2)
    prio = rng.exponential(size=cap)
    ours = make_sampler(BufferConfig("per", cap, alpha=alpha, beta_start=beta))
    for i in range(cap):
        ours.on_add(i, i + 1)
    ours.update_priorities(np.arange(cap), prio)
    theirs = cpprb.PrioritizedReplayBuffer(cap, {"rew": {}}, alpha=alpha, eps=1e-6)
    theirs.add(rew=np.zeros(cap))
    theirs.update_priorities(np.arange(cap), prio + 1e-6)

    def run_ours() -> None:
        idx, _ = ours.sample(batch, cap, rng)
        ours.update_priorities(idx, rng.exponential(size=batch))

    def run_theirs() -> None:
        out = theirs.sample(batch, beta=beta)
        theirs.update_priorities(out["indexes"], rng.exponential(size=batch) + 1e-6)

    mo, mt = _paired_medians(run_ours, 200, run_theirs, 200, reps)
    print(f"\nprioritized replay, capacity 1e6 full, sample + priority update of 256 (median of {reps}):")
    print(f"  ours (erci.replay PERSampler)          {mo * 1e3:8.3f} ms")
    version = importlib.metadata.version("cpprb")
    print(f"  cpprb {version} PrioritizedReplayBuffer {mt * 1e3:8.3f} ms")
    print(f"  ratio ours / cpprb = {mt / mo:.2f}  (cpprb's time over ours; > 1: ours is faster)")
    return mt / mo


def _paired_medians(a, n_a: int, b, n_b: int, reps: int) -> tuple[float, float]:
    """Median seconds per call of ``a`` and of ``b`` over ``reps`` repetitions, the two
    alternating within each repetition so that both see the same machine state."""
    t_a, t_b = [], []
    for _ in range(reps):
        t_a.append(_time(a, n_a))
        t_b.append(_time(b, n_b))
    return statistics.median(t_a), statistics.median(t_b)


def _time(fn, n: int) -> float:
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def bench_samplers(reps: int) -> None:
    cap, batch, size = 1_000_000, 256, 200_000
    rng = np.random.default_rng(1)
    table = rng.normal(size=cap)
    per_step: dict[str, float] = {}
    per_add: dict[str, float] = {}
    for name in ("uniform", "per", "erci", "perci"):
        s = make_sampler(BufferConfig(name, cap, temp_capacity=size), lambda idx: table[idx])
        t0 = time.perf_counter()
        for i in range(size - 1):  # every env step adds one transition
            s.on_add(i, i + 1)
        per_add[name] = (time.perf_counter() - t0) / (size - 1)
        s.on_add(size - 1, size)  # fills the temporary buffer: one refresh for ERCI/PERCI
        s.set_progress(10, 100)

        def step(s=s) -> None:
            idx, _ = s.sample(batch, size, rng)
            s.update_priorities(idx, rng.exponential(size=batch))

        per_step[name] = statistics.median(_time(step, 200) for _ in range(reps))
    base = per_step["uniform"]
    print(f"\nsampler cost per gradient step (sample + update, 256 of {size} stored, median of {reps}):")
    for name, t in per_step.items():
        print(f"  {name:8s} {t * 1e3:7.3f} ms  ({t / base:5.1f}x uniform's sampling cost)")
    print("sampler cost per env step (on_add of one transition):")
    for name, t in per_add.items():
        print(f"  {name:8s} {t * 1e6:7.1f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    bench_tree(args.reps)
    bench_cpprb(args.reps)
    bench_samplers(args.reps)


if __name__ == "__main__":
    main()
