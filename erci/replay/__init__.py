"""Experience replay: ring storage plus one of four samplers (uniform, PER, ERCI, PERCI).

This package knows nothing of the causal module: ERCI and PERCI take a strength
provider (a callable) and call it when their temporary buffer is full.
"""

from __future__ import annotations

import numpy as np
import torch

from erci.config import CAUSAL_BUFFERS, BufferConfig
from erci.replay.samplers import (
    ERCISampler,
    PERCISampler,
    PERSampler,
    Sampler,
    StrengthProvider,
    UniformSampler,
)
from erci.replay.storage import Batch, TransitionStorage, TransitionView
from erci.replay.sum_tree import SumTree

__all__ = ["Batch", "ReplayBuffer", "Sampler", "StrengthProvider", "SumTree", "TransitionStorage",
           "TransitionView", "make_sampler"]


def make_sampler(buffer: BufferConfig, provider: StrengthProvider | None = None, *,
                 learning_starts: int = 0) -> Sampler:
    """The sampler a :class:`~erci.config.BufferConfig` describes (the ``buffer.*`` keys):
    the one place where the buffer's keys become a sampler's, for ``erci.train`` and the
    public replay (``erci.api.build_replay``) alike.

    ERCI and PERCI take a strength provider (``erci.causal.provider.CausalProvider``, or any
    callable slots -> strengths), except the known-harm positive control
    (``strengths=warmup``), whose causal half is uniform over the first ``learning_starts``
    transitions (the random warm-up) and which takes none. ``learning_starts`` is also the
    part kept out of the temporary buffer when ``analyse_warmup`` is false. The config is
    expected to be validated (``erci.config.validate_buffer``); the sampler refuses a
    missing or extra provider."""
    b = buffer
    if b.name == "uniform":
        return UniformSampler()
    if b.name == "per":
        return PERSampler(b.capacity, b.alpha, b.beta_start, b.beta_end, b.priority_eps)
    if b.name not in CAUSAL_BUFFERS:
        raise ValueError(f"buffer.name: unknown sampler {b.name!r}")
    warmup = learning_starts if b.strengths == "warmup" else None
    temp_start = 0 if b.analyse_warmup else learning_starts
    if b.name == "erci":
        return ERCISampler(b.capacity, provider, b.eta, b.temperature, b.temp_capacity, b.signed_strength,
                           b.importance_sampling, b.beta_start, b.beta_end, b.weight_scope, temp_start,
                           b.stratified, warmup)
    return PERCISampler(b.capacity, provider, b.eta, b.temperature, b.temp_capacity, b.alpha, b.beta_start,
                        b.beta_end, b.priority_eps, b.signed_strength, b.weight_scope, temp_start, b.stratified,
                        b.perci_mix, warmup)


class ReplayBuffer:
    """Storage + sampler: what the training loop adds to and samples batches from."""

    def __init__(self, storage: TransitionStorage, sampler: Sampler, device: torch.device) -> None:
        self.storage, self.sampler, self.device = storage, sampler, device
        self.pending: int | None = None  # slot announced by begin_add, data not yet stored

    def __len__(self) -> int:
        return self.storage.size

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
            terminated: bool, episode: int, step: int) -> int:
        index = self.storage.add(obs, action, reward, next_obs, terminated, episode, step)
        self.sampler.on_add(index, self.storage.size)
        return index

    def begin_add(self) -> int | None:
        """Announce the next transition before its data exists, so that batches can be drawn
        while the environment computes it (``env.async_step``).

        The sampler's state after ``on_add`` depends on the slot only, not on the data, so
        drawing now draws exactly what drawing after ``add`` would. Returns the slot, or
        None when the sampler needs the data at once (a causal refresh is due): use ``add``.
        """
        if self.sampler.needs_data_on_add():
            return None
        self.pending = self.storage.ptr
        self.sampler.on_add(self.pending, self._size())
        return self.pending

    def finish_add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
                   terminated: bool, episode: int, step: int) -> int:
        """Store the data of the slot that ``begin_add`` announced."""
        index = self.storage.add(obs, action, reward, next_obs, terminated, episode, step)
        if index != self.pending:
            raise RuntimeError(f"finish_add stored slot {index}, but slot {self.pending} was announced")
        self.pending = None
        return index

    def _size(self) -> int:
        """Stored transitions, counting an announced one."""
        n = self.storage.size
        return n if self.pending is None else min(n + 1, self.storage.capacity)

    def draw(self, batch_size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Slots and IS weights of a batch (an announced slot may be among them)."""
        return self.sampler.sample(batch_size, self._size(), rng)

    def batch(self, indices: np.ndarray, weights: np.ndarray) -> Batch:
        if self.pending is not None and np.any(indices == self.pending):
            raise RuntimeError(f"slot {self.pending} was drawn before its data was stored (finish_add first)")
        return self.storage.batch(indices, weights, self.device)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        return self.batch(*self.draw(batch_size, rng))

    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray) -> None:
        self.sampler.update_priorities(indices, td_abs)

    def state_dict(self) -> dict:
        return {"storage": self.storage.state_dict(), "sampler": self.sampler.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.storage.load_state_dict(state["storage"])
        self.sampler.load_state_dict(state["sampler"])
