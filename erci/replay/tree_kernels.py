"""Compiled loops of :class:`erci.replay.sum_tree.SumTree` (numba, cached on disk).

The numpy version walked the tree level by level over the whole batch: ~20 levels of
small array operations for a 10^6-leaf tree, each paying numpy's per-call cost. These
loops keep its order (the outer loop over levels, the inner over the batch): the loads
of one level are independent, so the CPU overlaps their cache misses in the lower
levels, where a walk per item (one chain of dependent misses each) was 3-4x slower.
Same arithmetic as numpy (the same comparisons in the descent, parent = left + right on
the way up), so trees and sampled leaves are bit for bit those of the numpy version.
Kept in their own module so runs that never build a sum tree (uniform replay) never
import numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def descend(tree: np.ndarray, prefix: np.ndarray, depth: int) -> np.ndarray:  # pragma: no cover - compiled
    """Node reached from the root for each prefix sum: go right (subtracting the left
    sum) when the prefix is at least the left child's sum."""
    n = prefix.size
    value = prefix.copy()
    node = np.ones(n, dtype=np.int64)
    for _ in range(depth):
        for j in range(n):
            child = node[j] << 1
            left = tree[child]
            if value[j] >= left:
                value[j] -= left
                child += 1
            node[j] = child
    return node


@njit(cache=True)
def write(tree: np.ndarray, nodes: np.ndarray, values: np.ndarray, depth: int) -> None:  # pragma: no cover
    """Write leaves in order (the last write to a node wins), then recompute their
    ancestors a level at a time from children that are already final (a parent shared by
    several leaves is recomputed to the same value each time)."""
    for j in range(nodes.size):
        tree[nodes[j]] = values[j]
    up = nodes.copy()
    for _ in range(depth):
        for j in range(up.size):
            parent = up[j] >> 1
            tree[parent] = tree[2 * parent] + tree[2 * parent + 1]
            up[j] = parent


@njit(cache=True)
def write_one(tree: np.ndarray, node: int, value: float) -> None:  # pragma: no cover - compiled
    tree[node] = value
    node >>= 1
    while node:
        tree[node] = tree[2 * node] + tree[2 * node + 1]
        node >>= 1
