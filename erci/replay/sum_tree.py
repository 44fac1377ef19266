"""Sum tree: O(log n) batch update and batch prefix-sum search.

This is the paper's "causal replay weight tree" and PER's priority tree. Leaves live at
``tree[n_leaves + i]``; node ``k`` holds ``tree[2k] + tree[2k + 1]``. The leaf count is
padded to a power of two with zero leaves, which are never sampled, so any capacity
works. Parents are recomputed from their children on every write, so sums never drift.
Checks and bookkeeping are numpy; the per-item tree walks are compiled loops
(:mod:`erci.replay.tree_kernels`).
"""

from __future__ import annotations

import functools
import math
from types import ModuleType

import numpy as np


@functools.cache
def _kernels() -> ModuleType:
    from erci.replay import tree_kernels

    return tree_kernels


class SumTree:
    """Non-negative weights over ``capacity`` slots with weighted sampling."""

    def __init__(self, capacity: int) -> None:
        if capacity <= 0:
            raise ValueError(f"SumTree capacity must be > 0, got {capacity}")
        self.capacity = int(capacity)
        self.n_leaves = 1 << max(0, (self.capacity - 1).bit_length())
        self.depth = self.n_leaves.bit_length() - 1
        self.tree = np.zeros(2 * self.n_leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    @property
    def leaves(self) -> np.ndarray:
        return self.tree[self.n_leaves:self.n_leaves + self.capacity]

    def get(self, indices: np.ndarray) -> np.ndarray:
        return self.tree[self.n_leaves + np.asarray(indices, dtype=np.int64)]

    def set(self, indices: np.ndarray | list[int], values: np.ndarray | float) -> None:
        """Write leaves (the last write wins among duplicate indices) and fix their ancestors."""
        idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
        vals = np.broadcast_to(np.asarray(values, dtype=np.float64), idx.shape)
        if idx.size == 0:
            return
        if np.any(idx < 0) or np.any(idx >= self.capacity):
            raise IndexError(f"SumTree index out of range [0, {self.capacity})")
        if not np.all(np.isfinite(vals)) or np.any(vals < 0):
            raise ValueError("SumTree values must be finite and >= 0")
        _kernels().write(self.tree, idx + self.n_leaves, np.ascontiguousarray(vals), self.depth)

    def set_one(self, index: int, value: float) -> None:
        """Write one leaf: the per-step add, without the batch path's array set-up."""
        if not 0 <= index < self.capacity:
            raise IndexError(f"SumTree index {index} out of range [0, {self.capacity})")
        if not (math.isfinite(value) and value >= 0):
            raise ValueError("SumTree values must be finite and >= 0")
        _kernels().write_one(self.tree, int(index) + self.n_leaves, float(value))

    def rebuild(self, values: np.ndarray) -> None:
        """Replace every leaf at once (O(n)); used after a causal refresh."""
        vals = np.asarray(values, dtype=np.float64)
        if vals.shape != (self.capacity,):
            raise ValueError(f"rebuild needs {self.capacity} values, got shape {vals.shape}")
        if not np.all(np.isfinite(vals)) or np.any(vals < 0):
            raise ValueError("SumTree values must be finite and >= 0")
        self.tree[:] = 0.0
        self.tree[self.n_leaves:self.n_leaves + self.capacity] = vals
        lo = self.n_leaves
        while lo > 1:
            hi, lo = lo, lo >> 1
            self.tree[lo:hi] = self.tree[2 * lo:2 * hi:2] + self.tree[2 * lo + 1:2 * hi:2]

    def find(self, prefix: np.ndarray) -> np.ndarray:
        """Leaf index whose cumulative interval contains each prefix sum (batch descent)."""
        value = np.ascontiguousarray(prefix, dtype=np.float64).reshape(-1)
        node = _kernels().descend(self.tree, value, self.depth).reshape(np.shape(prefix))
        tree = self.tree
        leaf = node - self.n_leaves
        # Rounding can carry a prefix at the very end of the total into an empty (zero
        # or padding) leaf; move those few to the last positive leaf before them.
        empty = tree[node] <= 0
        if empty.any():
            positive = np.flatnonzero(self.leaves > 0)
            pos = np.searchsorted(positive, leaf[empty], side="right") - 1
            leaf[empty] = positive[np.maximum(pos, 0)]
        return leaf

    def sample(self, n: int, rng: np.random.Generator, stratified: bool = True) -> np.ndarray:
        """Draw ``n`` leaves with probability proportional to their value.

        Stratified: one draw from each of ``n`` equal slices of the total (lower variance,
        the same marginal distribution of a uniformly chosen batch element as i.i.d.
        sampling).
        """
        total = self.total
        if total <= 0:
            raise ValueError("cannot sample from a SumTree whose total is 0")
        u = (np.arange(n) + rng.random(n)) * (total / n) if stratified else rng.random(n) * total
        return self.find(np.minimum(u, np.nextafter(total, 0.0)))
