"""Experience replay: ring storage plus one of four samplers (uniform, PER, ERCI, PERCI).

This package knows nothing of the causal module: ERCI and PERCI take a strength
provider (a callable) and call it when their temporary buffer is full.
"""

from __future__ import annotations

import numpy as np
import torch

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


def make_sampler(name: str, capacity: int, *, alpha: float = 0.6, beta_start: float = 0.4,
                 beta_end: float = 1.0, priority_eps: float = 1e-6, eta: float = 0.5,
                 temperature: float = 1.0, temp_capacity: int | None = None,
                 importance_sampling: bool = False, signed_strength: bool = False,
                 provider: StrengthProvider | None = None, weight_scope: str = "slots",
                 temp_start: int = 0, stratified: bool = True, perci_mix: str = "share",
                 warmup_weights: int | None = None) -> Sampler:
    """Build a sampler by name (the ``buffer.*`` keys of erci/config.py's BufferConfig).

    ERCI and PERCI need a strength provider (``erci.causal.provider.CausalProvider``, or
    any callable slots -> strengths) and ``temp_capacity``, the transitions per causal
    analysis: it has no default here because the paper's 100,000 never fills in a short
    run (``erci.causal.provider.refresh_capacity`` derives one from the run's length).
    ``weight_scope``, ``temp_start`` (transitions kept out of the temporary buffer, e.g. the
    random warm-up), ``stratified`` and ``perci_mix`` select readings of the paper's open
    steps (docs/causal.md, "Readings"); the defaults are the committed runs' reading.
    ``warmup_weights=n`` builds the known-harm positive control instead of causal weights
    (``buffer.strengths=warmup``): the causal half is uniform over the first n transitions,
    and no provider is taken. For
    your own training loop, ``erci.causal.CausalReplay`` builds all of it (docs/library.md)."""
    if name == "uniform":
        return UniformSampler()
    if name == "per":
        return PERSampler(capacity, alpha, beta_start, beta_end, priority_eps)
    if name in ("erci", "perci") and (provider is None) == (warmup_weights is None):
        raise ValueError(f"buffer={name} needs a causal-strength provider (or, for the warm-up control, "
                         "warmup_weights and no provider)")
    if name in ("erci", "perci") and temp_capacity is None:
        raise ValueError(f"buffer.temp_capacity: buffer={name} needs it (transitions per causal analysis; "
                         "the paper's is 100,000)")
    if name == "erci":
        assert temp_capacity is not None
        return ERCISampler(capacity, provider, eta, temperature, temp_capacity, signed_strength,
                           importance_sampling, beta_start, beta_end, weight_scope, temp_start, stratified,
                           warmup_weights)
    if name == "perci":
        assert temp_capacity is not None
        return PERCISampler(capacity, provider, eta, temperature, temp_capacity, alpha, beta_start,
                            beta_end, priority_eps, signed_strength, weight_scope, temp_start, stratified,
                            perci_mix, warmup_weights)
    raise ValueError(f"buffer.name: unknown sampler {name!r}")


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
