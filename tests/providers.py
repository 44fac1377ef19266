"""Strength providers with known outputs, for tests only.

They stand in for the causal module where a test needs to know exactly what strength
each transition gets. They live under tests/ so no user config can select them.
"""

from __future__ import annotations

import numpy as np


class TableProvider:
    """Returns ``table[index]`` for each slot and records every request."""

    def __init__(self, table: np.ndarray) -> None:
        self.table = np.asarray(table, dtype=np.float64)
        self.calls: list[np.ndarray] = []

    def __call__(self, indices: np.ndarray) -> np.ndarray:
        self.calls.append(indices.copy())
        return self.table[indices]


class StorageProvider:
    """Strength = a fixed function of each transition's episode and step, read from the
    real storage (what the causal module sees)."""

    def __init__(self, storage) -> None:
        self.storage = storage
        self.calls: list[np.ndarray] = []

    def __call__(self, indices: np.ndarray) -> np.ndarray:
        self.calls.append(indices.copy())
        view = self.storage.view(indices)
        return (view.episode % 3).astype(float) + 0.01 * view.step


def feed_episodes(replay, episodes: int, length: int = 10, seed: int = 0) -> None:
    """Add ``episodes`` episodes of ``length`` steps to a CausalReplay (3-d zero observations,
    one action): each episode's return has a random offset, and its first half rewards the
    action, so the causal module has a factor to find."""
    data, obs = np.random.default_rng(seed), np.zeros(3, dtype=np.float32)
    for _ in range(episodes):
        bonus = data.normal()
        for t in range(length):
            a = data.uniform(-1, 1, 1).astype(np.float32)
            replay.add(obs, a, float(bonus + a[0] * (t < length // 2)), obs, False, t == length - 1)
