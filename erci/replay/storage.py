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
    """Fixed-capacity float32 ring buffer; the oldest transition is overwritten first."""

    _FIELDS = ("obs", "actions", "rewards", "next_obs", "terminated", "episode", "step")

    def __init__(self, capacity: int, obs_dim: int, act_dim: int) -> None:
        self.capacity = int(capacity)
        # np.zeros maps pages lazily, so a 1M-slot buffer costs memory only as it fills.
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, act_dim), dtype=np.float32)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.episode = np.full(capacity, -1, dtype=np.int64)
        self.step = np.zeros(capacity, dtype=np.int64)
        self.ptr = 0
        self.size = 0

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
            terminated: bool, episode: int, step: int) -> int:
        """Store one transition; return the slot it went to."""
        i = self.ptr
        self.obs[i] = obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = float(terminated)
        self.episode[i] = episode
        self.step[i] = step
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        return i

    def batch(self, indices: np.ndarray, weights: np.ndarray, device: torch.device) -> Batch:
        def t(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(x).to(device, non_blocking=True)

        return Batch(t(self.obs[indices]), t(self.actions[indices]), t(self.rewards[indices]),
                     t(self.next_obs[indices]), t(self.terminated[indices]),
                     t(np.asarray(weights, dtype=np.float32)), indices)

    def view(self, indices: np.ndarray) -> TransitionView:
        idx = np.asarray(indices, dtype=np.int64)
        return TransitionView(idx, self.episode[idx].copy(), self.step[idx].copy(),
                              self.actions[idx].copy(), self.rewards[idx].copy())

    def state_dict(self) -> dict:
        """Only the filled slots, as tensors (safe for ``torch.load(weights_only=True)``).

        The tensors share memory with the arrays (no copy): a checkpoint of a 10^6-slot
        Humanoid buffer would otherwise need a second 2.7 GiB while it is written."""
        n = self.size
        state = {k: torch.from_numpy(getattr(self, k)[:n]) for k in self._FIELDS}
        state.update(ptr=self.ptr, size=self.size, capacity=self.capacity)
        return state

    def load_state_dict(self, state: dict) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"checkpoint replay capacity {state['capacity']} != buffer.capacity {self.capacity}")
        n = int(state["size"])
        for k in self._FIELDS:
            getattr(self, k)[:n] = state[k].numpy()
        self.ptr, self.size = int(state["ptr"]), n
