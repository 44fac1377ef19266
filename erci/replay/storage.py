"""Ring-array storage of transitions, separate from how they are sampled.

Each slot also records the episode id and the step inside that episode, so the causal
module can rebuild the action time series of the episodes a temporary buffer covers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    """A training batch as tensors on the agent's device; ``indices`` are storage slots."""

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    weights: torch.Tensor
    indices: np.ndarray


@dataclass
class TransitionView:
    """Read-only slice of the storage handed to a causal-strength provider."""

    indices: np.ndarray
    episode: np.ndarray
    step: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray


class TransitionStorage:
    """Fixed-capacity float32 ring buffer; the oldest transition is overwritten first.

    Observations are stored once. Inside an episode the next observation of slot i is
    the observation of slot i+1, so it is not stored again; only the last transition of
    an episode (and the newest one, until its successor arrives) keeps its next
    observation in a small side table. ``add`` compares the incoming observation with
    the previous transition's next observation, so a batch always returns exactly the
    ``next_obs`` that was added, whatever the caller does. This halves the memory of
    observation-dominated buffers (a 10^6-transition Humanoid replay: 2.7 -> 1.4 GiB).
    """

    _FIELDS = ("obs", "actions", "rewards", "terminated", "episode", "step")

    def __init__(self, capacity: int, obs_dim: int, act_dim: int) -> None:
        self.capacity = int(capacity)
        self.obs_dim = int(obs_dim)
        # np.zeros maps pages lazily, so a 1M-slot buffer costs memory only as it fills.
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, act_dim), dtype=np.float32)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.episode = np.full(capacity, -1, dtype=np.int64)
        self.step = np.zeros(capacity, dtype=np.int64)
        self.has_final = np.zeros(capacity, dtype=bool)  # next obs lives in self._final
        self._final: dict[int, np.ndarray] = {}
        self.ptr = 0
        self.size = 0

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
            terminated: bool, episode: int, step: int) -> int:
        """Store one transition; return the slot it went to."""
        i = self.ptr
        prev = (i - 1) % self.capacity
        if self.size and self.has_final[prev] and np.array_equal(self._final[prev], obs):
            # the previous transition's next observation is this one's observation
            del self._final[prev]
            self.has_final[prev] = False
        self.obs[i] = obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.terminated[i] = float(terminated)
        self.episode[i] = episode
        self.step[i] = step
        self._final[i] = np.array(next_obs, dtype=np.float32).reshape(self.obs_dim)
        self.has_final[i] = True
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        return i

    def next_obs(self, indices: np.ndarray) -> np.ndarray:
        """The next observations of the given slots, (len(indices), obs_dim) float32."""
        out = self.obs[(indices + 1) % self.capacity]
        for k in np.flatnonzero(self.has_final[indices]):
            out[k] = self._final[int(indices[k])]
        return out

    def batch(self, indices: np.ndarray, weights: np.ndarray, device: torch.device) -> Batch:
        def t(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(x).to(device, non_blocking=True)

        return Batch(t(self.obs[indices]), t(self.actions[indices]), t(self.rewards[indices]),
                     t(self.next_obs(indices)), t(self.terminated[indices]),
                     t(np.asarray(weights, dtype=np.float32)), indices)

    def view(self, indices: np.ndarray) -> TransitionView:
        idx = np.asarray(indices, dtype=np.int64)
        return TransitionView(idx, self.episode[idx].copy(), self.step[idx].copy(),
                              self.actions[idx].copy(), self.rewards[idx].copy())

    @property
    def final_count(self) -> int:
        """Slots whose next observation is kept in the side table (episode ends, the newest)."""
        return len(self._final)

    def nbytes(self) -> int:
        """Bytes held by the stored transitions (arrays plus the side table)."""
        arrays = sum(getattr(self, k).nbytes for k in self._FIELDS) + self.has_final.nbytes
        return arrays + self.final_count * self.obs_dim * 4

    def state_dict(self) -> dict:
        """Only the filled slots, as tensors (safe for ``torch.load(weights_only=True)``).

        The tensors share memory with the arrays (no copy): a checkpoint of a 10^6-slot
        Humanoid buffer would otherwise need a second 1.4 GiB while it is written."""
        n = self.size
        state = {k: torch.from_numpy(getattr(self, k)[:n]) for k in self._FIELDS}
        slots = np.array(sorted(self._final), dtype=np.int64)
        final = np.stack([self._final[int(j)] for j in slots]) if slots.size else np.zeros((0, self.obs_dim),
                                                                                           np.float32)
        state.update(final_slots=torch.from_numpy(slots), final_next_obs=torch.from_numpy(final),
                     ptr=self.ptr, size=self.size, capacity=self.capacity)
        return state

    def load_state_dict(self, state: dict) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"checkpoint replay capacity {state['capacity']} != buffer.capacity {self.capacity}")
        n = int(state["size"])
        for k in self._FIELDS:
            getattr(self, k)[:n] = state[k].numpy()
        self.ptr, self.size = int(state["ptr"]), n
        self.has_final[:] = False
        if "next_obs" in state:  # checkpoints written before observations were stored once
            next_obs = state["next_obs"].numpy()
            succ = (np.arange(n) + 1) % self.capacity
            final = np.flatnonzero((succ >= n) | (succ == self.ptr)
                                   | ~np.all(next_obs == self.obs[np.minimum(succ, n - 1)], axis=1))
            self._final = {int(j): next_obs[j].copy() for j in final}
        else:
            slots, final = state["final_slots"].numpy(), state["final_next_obs"].numpy()
            self._final = {int(j): final[r].copy() for r, j in enumerate(slots)}
        self.has_final[list(self._final)] = True
