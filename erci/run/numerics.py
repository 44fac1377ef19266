"""Pin what decides a training process's float arithmetic before a run starts.

Measured (docs/reproducibility.md): MKL splits the reduction of a one-row GEMM (the actor's
weight gradient, an action for one observation) across threads, so the same run computed
with 1 and with 2 torch threads differs in the last bits from its first actor update on.
A run must therefore not inherit its thread count from whatever ran before it in the
process (a test process, a notebook, an earlier ``train`` call), nor from a launcher's
environment, and OpenMP must not shrink its thread teams when the machine is busy
(``OMP_DYNAMIC=true`` makes libgomp size each team by the load average).
"""

from __future__ import annotations

import contextlib
import logging
from typing import Any

import torch

from erci.run.provenance import openmp_runtimes, usable_cpus

log = logging.getLogger("erci.run.numerics")


def resolve_threads(cfg: Any) -> int:
    """The run's torch thread count from its config alone: ``torch_threads`` if > 0, else
    one per CPU this process may use, one fewer with ``env.async_step`` (its environment
    worker needs a core of its own: 2 threads beside it ran 0.86x)."""
    if cfg.torch_threads > 0:
        return int(cfg.torch_threads)
    n = usable_cpus()
    return max(1, n - 1) if cfg.env.async_step else n


def pin_threads(cfg: Any) -> int:
    """Set torch's thread count to :func:`resolve_threads` and switch OpenMP's dynamic team
    sizing off; return the thread count. Call it at the start of every run."""
    threads = resolve_threads(cfg)
    if torch.get_num_threads() != threads:
        torch.set_num_threads(threads)
    for lib in openmp_runtimes():
        with contextlib.suppress(AttributeError):
            if lib.omp_get_dynamic():
                log.info("OpenMP dynamic thread adjustment was on (OMP_DYNAMIC): switched off, "
                         "so the machine's load cannot change the run's arithmetic")
                lib.omp_set_dynamic(0)
    return threads
