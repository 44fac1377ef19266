"""Peak memory of a paper-profile Humanoid replay buffer (10^6 transitions).

Fills the real storage through its own ``add`` (and the ERCI/PERCI sampler state) with
10^6 transitions of Humanoid-v5's sizes (348-D observations, 17-D actions) and reports
resident memory (VmRSS / VmHWM from /proc) before and after, next to the bytes the
storage needs and what a storage with a second next_obs array would need.

    .venv/bin/python scripts/bench_memory.py [--n 1000000] [--buffer perci]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from erci.config import BufferConfig
from erci.replay import make_sampler
from erci.replay.storage import TransitionStorage


def rss_mb() -> tuple[float, float]:
    fields = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        k, _, v = line.partition(":")
        if k in ("VmRSS", "VmHWM"):
            fields[k] = int(v.split()[0]) / 1024
    return fields["VmRSS"], fields["VmHWM"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--buffer", default="perci", choices=["uniform", "per", "erci", "perci"])
    ap.add_argument("--episode-len", type=int, default=1000, help="Humanoid-v5's time limit")
    args = ap.parse_args()
    obs_dim, act_dim, n = 348, 17, args.n
    before, _ = rss_mb()
    storage = TransitionStorage(n, obs_dim, act_dim)
    sampler = make_sampler(BufferConfig(args.buffer, n, temp_capacity=min(100_000, n)), lambda idx: np.zeros(len(idx)))
    allocated, _ = rss_mb()
    rng = np.random.default_rng(0)
    pool = rng.standard_normal((args.episode_len + 1, obs_dim), dtype=np.float32)
    a = rng.standard_normal(act_dim, dtype=np.float32)
    step = 0
    for t in range(n):  # the training loop's own add(): episodes of --episode-len steps
        storage.add(pool[step], a, 1.0, pool[step + 1], False, t // args.episode_len, step)
        step = (step + 1) % args.episode_len
    sampler.on_add(0, n)  # one real add on the full pool
    if hasattr(sampler, "causal"):
        sampler.causal.refresh(np.arange(n), np.zeros(n), n)
    after, peak = rss_mb()
    need = storage.nbytes() / 2**20
    naive = (storage.nbytes() - storage.final_count * obs_dim * 4 + storage.obs.nbytes) / 2**20
    print(f"Humanoid-sized replay, {n:,} transitions, sampler {args.buffer}:")
    print(f"  storage needs              {need:9.1f} MiB ({need * 2**20 / n:.0f} bytes per transition; "
          f"{naive:.1f} MiB with a second next_obs array)")
    print(f"  RSS before / allocated     {before:9.1f} / {allocated:.1f} MiB (np.zeros maps pages lazily)")
    print(f"  RSS filled / peak          {after:9.1f} / {peak:.1f} MiB")
    print(f"  overhead beyond the arrays {after - before - need:9.1f} MiB (sampler trees, strengths)")


if __name__ == "__main__":
    main()
