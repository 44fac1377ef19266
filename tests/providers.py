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
