"""The causal module as ERCI/PERCI's strength provider, with one JSON record per refresh.

Records go to ``<run_dir>/causal_records.jsonl`` (one line per analysis, fallbacks
included), flushed and fsynced as they are written, so ``erci.explain`` can draw any
run after the fact.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import logging
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from erci.causal.pipeline import analyse_episodes, group_episodes
from erci.replay.storage import TransitionStorage

log = logging.getLogger(__name__)
RECORDS = "causal_records.jsonl"


@contextlib.contextmanager
def keep_torch_threads() -> Iterator[None]:
    """Restore torch's intra-op thread count after the block if something in it changed it.

    The first TICC call of a training process left torch's OpenMP pool at every core
    (observed with torch 2.13, numba's OpenMP threading layer and scikit-learn's and the
    system's libgomp loaded beside torch's; it depends on import order), so a run with
    ``torch_threads=1`` silently ran its updates on two threads after its first refresh,
    competing with the other sweep worker. Logged once per process when it happens."""
    threads = torch.get_num_threads()
    try:
        yield
    finally:
        now = torch.get_num_threads()
        if now != threads:
            torch.set_num_threads(threads)
            _log_threads_reset(threads, now)


@functools.cache  # once per process and pair of counts
def _log_threads_reset(threads: int, changed_to: int) -> None:
    log.info("the causal analysis changed torch's thread count from %d to %d; restored to %d",
             threads, changed_to, threads)


class CausalProvider:
    """Callable: storage slots -> causal strengths (or None when the analysis fell back)."""

    def __init__(self, params: dict[str, Any], storage: TransitionStorage, records_path: Path | None,
                 seed: int) -> None:
        self.params = params
        self.storage = storage
        self.records_path = records_path
        self.seed = seed
        self.n_calls = 0

    def resume(self, n_calls: int) -> None:
        """Continue after ``n_calls`` analyses: drop records a killed run wrote after its
        last checkpoint (the resumed run writes them again, identically)."""
        self.n_calls = n_calls
        if self.records_path is not None and self.records_path.exists():
            lines = self.records_path.read_text().splitlines(keepends=True)
            self.records_path.write_text("".join(lines[:n_calls]))

    def __call__(self, indices: np.ndarray) -> np.ndarray | None:
        view = self.storage.view(indices)
        episodes = group_episodes(view.indices, view.episode, view.step, view.actions, view.rewards)
        rng = np.random.default_rng([self.seed, self.n_calls])
        t0 = time.perf_counter()
        with keep_torch_threads():
            analysis = analyse_episodes(episodes, self.params, rng)
        record = {"refresh": self.n_calls, "episode_ids": [int(view.episode.min()), int(view.episode.max())],
                  "wall_s": round(time.perf_counter() - t0, 4), **analysis.record}
        self.n_calls += 1
        self._write(record)
        if not analysis.ok:
            return None
        assert analysis.strengths_by_episode is not None
        slots = np.concatenate([e.slots for e in episodes])
        values = np.concatenate(analysis.strengths_by_episode)
        out = np.empty(len(indices), dtype=np.float64)
        order = np.argsort(slots)
        out[:] = values[order[np.searchsorted(slots[order], indices)]]
        return out

    def _write(self, record: dict[str, Any]) -> None:
        if self.records_path is None:
            return
        with open(self.records_path, "a") as f:
            f.write(json.dumps(record, default=_json_default) + "\n")
            f.flush()
            os.fsync(f.fileno())


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def make_provider(cfg, storage: TransitionStorage, run_dir: Path) -> CausalProvider:  # noqa: ANN001 (RunConfig)
    params = dataclasses.asdict(cfg.causal)
    return CausalProvider(params, storage, Path(run_dir) / RECORDS, cfg.seed)
