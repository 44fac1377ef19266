"""The sum tree agrees with plain numpy references under random use."""

from __future__ import annotations

import numpy as np
import pytest

from erci.replay.sum_tree import SumTree


def reference_find(leaves: np.ndarray, prefix: np.ndarray) -> np.ndarray:
    # Leaf i covers [cumsum[i-1], cumsum[i]); zero leaves cover nothing.
    return np.searchsorted(np.cumsum(leaves), prefix, side="right")


@pytest.mark.parametrize("capacity", [1, 2, 3, 7, 64, 1000])
def test_interleaved_add_update_sample_matches_reference(capacity: int):
    rng = np.random.default_rng(capacity)
    tree, ref = SumTree(capacity), np.zeros(capacity)
    twin = SumTree(capacity)  # the same writes, single leaves through the batch path
    for _ in range(300):
        op = rng.integers(3)
        if op == 0:  # one add (as the replay does on every env step)
            i = int(rng.integers(capacity))
            v = float(rng.exponential())
            tree.set_one(i, v)
            twin.set([i], v)
            ref[i] = v
        elif op == 1:  # batch update with duplicate indices: the last write wins
            idx = rng.integers(capacity, size=int(rng.integers(1, 40)))
            vals = rng.exponential(size=idx.size) * (rng.random(idx.size) > 0.2)
            tree.set(idx, vals)
            twin.set(idx, vals)
            for i, v in zip(idx, vals, strict=True):
                ref[i] = v
        elif ref.sum() > 0:
            prefix = rng.random(64) * ref.sum()
            got = tree.find(prefix)
            assert np.all(ref[got] > 0), "sampled a zero-weight leaf"
            want = reference_find(ref, prefix)
            # Away from interval boundaries both must agree exactly.
            cs = np.cumsum(ref)
            safe = np.min(np.abs(cs[None, :] - prefix[:, None]), axis=1) > 1e-9 * ref.sum()
            assert np.array_equal(got[safe], want[safe])
        assert tree.total == pytest.approx(ref.sum(), rel=1e-12, abs=1e-12)
        assert np.array_equal(tree.leaves, ref)
    assert np.array_equal(tree.tree, twin.tree)
    # every internal node is exactly the sum of its children
    n = tree.n_leaves
    assert np.array_equal(tree.tree[1:n], tree.tree[2:2 * n:2] + tree.tree[3:2 * n:2])


def level_walk_set(tree: np.ndarray, n_leaves: int, depth: int, idx: np.ndarray, vals: np.ndarray) -> None:
    """The numpy writer the compiled loops replaced: leaves (last write wins), then whole
    levels of parents at once."""
    uniq, first = np.unique(idx[::-1], return_index=True)
    nodes = uniq + n_leaves
    tree[nodes] = vals[::-1][first]
    for _ in range(depth):
        nodes >>= 1
        tree[nodes] = tree[nodes << 1] + tree[(nodes << 1) + 1]


def level_walk_find(tree: np.ndarray, n_leaves: int, depth: int, prefix: np.ndarray) -> np.ndarray:
    value, node = prefix.copy(), np.ones(prefix.shape, dtype=np.int64)
    for _ in range(depth):
        node <<= 1
        left = tree[node]
        go_right = value >= left
        value -= left * go_right
        node += go_right
    return node - n_leaves


@pytest.mark.parametrize("capacity", [1, 5, 1000, 1 << 16])
def test_compiled_walks_equal_the_numpy_level_walks_bit_for_bit(capacity: int):
    # Same arithmetic in another order of loops: trees and sampled leaves must be identical,
    # so runs reproduce those made before the loops were compiled.
    rng = np.random.default_rng(capacity + 1)
    tree = SumTree(capacity)
    ref = np.zeros_like(tree.tree)
    for _ in range(50):
        idx = rng.integers(capacity, size=int(rng.integers(1, 300)))
        vals = rng.exponential(size=idx.size) * (rng.random(idx.size) > 0.3)
        tree.set(idx, vals)
        level_walk_set(ref, tree.n_leaves, tree.depth, idx, vals)
        assert np.array_equal(tree.tree, ref)
        if tree.total > 0:
            prefix = np.minimum(rng.random(256) * tree.total, np.nextafter(tree.total, 0.0))
            want = level_walk_find(ref, tree.n_leaves, tree.depth, prefix)
            got = tree.find(prefix)
            landed = ref[want + tree.n_leaves] > 0  # find moves only rounding strays off empty leaves
            assert landed.mean() > 0.99
            assert np.array_equal(got[landed], want[landed])


def test_rebuild_equals_incremental_sets():
    rng = np.random.default_rng(0)
    vals = rng.exponential(size=37)
    a, b = SumTree(37), SumTree(37)
    a.rebuild(vals)
    b.set(np.arange(37), vals)
    assert np.allclose(a.tree, b.tree, rtol=1e-12)


def test_sampling_frequencies_match_leaves():
    from scipy.stats import chisquare

    rng = np.random.default_rng(1)
    vals = rng.exponential(size=20) + 0.05
    tree = SumTree(20)
    tree.set(np.arange(20), vals)
    draws = np.concatenate([tree.sample(256, rng) for _ in range(500)])
    counts = np.bincount(draws, minlength=20)
    expected = vals / vals.sum() * draws.size
    assert chisquare(counts, expected).pvalue > 1e-3
    # the test has power: the same draws are far from uniform
    assert chisquare(counts, np.full(20, draws.size / 20)).pvalue < 1e-6


def test_last_prefix_lands_on_a_positive_leaf():
    tree = SumTree(5)  # padded to 8 leaves; slots 5..7 must never be drawn
    tree.set([0, 4], [1.0, 2.0])
    got = tree.find(np.array([0.0, 0.999999, 1.0, 2.9999999, np.nextafter(3.0, 0)]))
    assert set(got.tolist()) <= {0, 4}


def test_bad_values_are_rejected():
    tree = SumTree(4)
    with pytest.raises(ValueError):
        tree.set([0], -1.0)
    with pytest.raises(ValueError):
        tree.set([0], np.nan)
    with pytest.raises(IndexError):
        tree.set([4], 1.0)
    for bad in (-1.0, np.nan, np.inf):
        with pytest.raises(ValueError):
            tree.set_one(0, bad)
    with pytest.raises(IndexError):
        tree.set_one(4, 1.0)
    with pytest.raises(ValueError):
        tree.sample(3, np.random.default_rng(0))
