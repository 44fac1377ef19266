"""The causal module as ERCI/PERCI's strength provider, with one JSON record per refresh:
the one adapter between causal/ and replay/ (``erci.api.build_replay`` builds it).

Records go to ``<run_dir>/causal_records.jsonl`` (one line per analysis, fallbacks
included), flushed and fsynced as they are written, so ``erci.explain`` can draw any
run after the fact.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from erci.causal.pipeline import analyse_episodes, group_episodes, strengths_by_label
from erci.config import STRENGTH_SCALES, STRENGTH_SOURCES, CausalConfig, check_choice
from erci.replay.storage import TransitionStorage

log = logging.getLogger(__name__)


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


def derangement(n: int, rng: np.random.Generator) -> np.ndarray:
    """A uniformly random permutation of range(n) with no fixed point (n >= 2): the
    placebo moves every TSCF's strength to another TSCF."""
    if n < 2:
        raise ValueError(f"a derangement needs at least 2 elements, got {n}")
    while True:  # about e tries on average
        p = rng.permutation(n)
        if not np.any(p == np.arange(n)):
            return p


def weight_strengths(tau: dict[str, float], outcome_sd: float, scale: str, source: str,
                     rng: np.random.Generator) -> tuple[dict[str, float], dict[str, str] | None]:
    """The per-TSCF strengths that become replay weights, and the placebo's mapping.

    ``scale="outcome_sd"`` divides tau (return units) by the refresh's standard deviation
    of the return: the weights then do not change when every return is multiplied by a
    constant, and strengths from refreshes with wide and narrow return spreads are on one
    scale (DESIGN §3). ``source="shuffled"`` (the placebo) gives TSCF i the strength of
    TSCF p(i) for a random derangement p; ``source="zero"`` (the flat control) gives every
    TSCF 0, so the weights stay equal."""
    names = sorted(tau, key=lambda k: int(k[1:]))
    div = outcome_sd if scale == "outcome_sd" else 1.0
    z = {k: tau[k] / div for k in names}
    if source == "zero":
        return {k: 0.0 for k in names}, None
    if source != "shuffled":
        return z, None
    perm = derangement(len(names), rng)
    mapping = {names[i]: names[int(perm[i])] for i in range(len(names))}
    return {k: z[mapping[k]] for k in names}, mapping


class CausalProvider:
    """Callable: storage slots -> causal replay strengths (or None when the analysis fell back).

    ERCI's and PERCI's samplers call it when their temporary buffer is full. ``config`` is
    the analysis' :class:`~erci.config.CausalConfig`; ``strength_scale`` and ``strengths``
    are ``buffer.strength_scale`` (outcome_sd: z = tau / sd of the refresh's returns) and
    ``buffer.strengths`` (causal, or a control: shuffled, zero). Each analysis' record is
    appended to ``records_path`` (JSON lines) when one is given and kept as
    ``last_record``."""

    def __init__(self, config: CausalConfig, storage: TransitionStorage, records_path: Path | None = None,
                 seed: int = 0, strength_scale: str = "outcome_sd", strengths: str = "causal") -> None:
        if not isinstance(config, CausalConfig):
            # a dict used to be the interface; say how to pass it rather than fail later
            raise TypeError(f"CausalProvider takes an erci.config.CausalConfig, got {type(config).__name__} "
                            "(for a dict of knobs: CausalConfig(**knobs))")
        check_choice("buffer.strength_scale", strength_scale, STRENGTH_SCALES)
        check_choice("buffer.strengths", strengths, STRENGTH_SOURCES)
        if strengths == "warmup":
            raise ValueError("buffer.strengths=warmup is the sampler's fixed-weight control: it takes no "
                             "causal provider (erci.replay.make_sampler builds it without one)")
        self.config = config
        self.storage = storage
        self.records_path = Path(records_path) if records_path is not None else None
        self.seed = seed
        self.strength_scale = strength_scale
        self.strengths = strengths
        self.n_calls = 0
        self.last_record: dict[str, Any] | None = None
        # an analysis whose strengths became weights waits for record_dose (the sampler's
        # dose after the refresh) before its record is written
        self._pending: dict[str, Any] | None = None
        # called with every analysis' record as it is made (the dose is added to it in place)
        self.on_record: Callable[[dict[str, Any]], None] | None = None

    def resume(self, n_calls: int) -> None:
        """Continue after ``n_calls`` analyses: drop records a killed run wrote after its
        last checkpoint (the resumed run writes them again, identically)."""
        self.n_calls = n_calls
        if self.records_path is not None and self.records_path.exists():
            lines = self.records_path.read_text().splitlines(keepends=True)
            self.records_path.write_text("".join(lines[:n_calls]))

    def record_dose(self, dose: dict[str, float]) -> None:
        """Complete the last analysis' record with the dose its weights give (the sampler's
        ``causal_tv`` and ``redirected_share`` right after the refresh) and write it."""
        if self._pending is None:
            raise RuntimeError("record_dose: no refresh is waiting for its dose")
        record, self._pending = self._pending, None
        record.update({f"{k}_after_refresh": float(v) for k, v in dose.items()})
        self._write(record)

    def flush(self) -> None:
        """Write a record still waiting for its dose (a sampler that reports none)."""
        if self._pending is not None:
            record, self._pending = self._pending, None
            self._write(record)

    def __call__(self, indices: np.ndarray) -> np.ndarray | None:
        self.flush()
        view = self.storage.view(indices)
        episodes = group_episodes(view.indices, view.episode, view.step, view.actions, view.rewards)
        rng = np.random.default_rng([self.seed, self.n_calls])
        t0 = time.perf_counter()
        with keep_torch_threads():
            analysis = analyse_episodes(episodes, self.config, rng)
        record = {"refresh": self.n_calls, "episode_ids": [int(view.episode.min()), int(view.episode.max())],
                  "wall_s": round(time.perf_counter() - t0, 4), **analysis.record}
        by_episode = None
        if analysis.ok:
            assert analysis.tscfs is not None
            # its own stream, so the placebo's analysis draws exactly what ERCI's would
            z, mapping = weight_strengths(analysis.tscf_strength, analysis.record["outcome_sd"],
                                          self.strength_scale, self.strengths,
                                          np.random.default_rng([self.seed, self.n_calls, 1]))
            record.update({"strength_scale": self.strength_scale, "strength_source": self.strengths,
                           "weight_strength": z, "placebo_mapping": mapping})
            by_episode = strengths_by_label(z, analysis.tscfs.labels)
        self.n_calls += 1
        self.last_record = record
        if self.on_record is not None:
            self.on_record(record)
        if by_episode is None:
            self._write(record)
            return None
        self._pending = record
        slots = np.concatenate([e.slots for e in episodes])
        values = np.concatenate(by_episode)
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
