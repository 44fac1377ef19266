"""The compiled DTW k-means (erci/causal/tscf/dtw.py) computes what tslearn computes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from erci.causal.tscf import dtw

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="h5py not installed")
    from tslearn.barycenters import dtw_barycenter_averaging_petitjean
    from tslearn.clustering import TimeSeriesKMeans
    from tslearn.metrics import cdist_dtw, dtw_path
    from tslearn.utils import to_time_series_dataset


class LegacyRandomState:
    """tslearn draws from a RandomState; this lets dtw.fit draw the same numbers."""

    def __init__(self, seed: int) -> None:
        self.rs = np.random.RandomState(seed)

    def integers(self, n: int) -> int:
        return self.rs.randint(n)

    def random(self, n: int) -> np.ndarray:
        return self.rs.random_sample(n)


def ragged(rng: np.random.Generator, n: int = 40, d: int = 2, longest: int = 30) -> list[np.ndarray]:
    return [rng.normal(size=(int(rng.integers(1, longest)), d)) for _ in range(n)]


def three_shapes(rng: np.random.Generator, n: int = 60) -> list[np.ndarray]:
    out = []
    for i in range(n):
        c, length = i % 3, int(rng.integers(4, 20))
        base = np.stack([np.linspace(0, 1, length) * (c - 1), np.full(length, float(c))], axis=1)
        out.append(base + 0.3 * rng.normal(size=(length, 2)))
    return out


@pytest.mark.parametrize("radius", [None, 1, 3])
def test_distance_matrix_equals_tslearn(radius: int | None):
    rng = np.random.default_rng(0)
    segs, centres = ragged(rng), rng.normal(size=(5, 25, 2))
    params = {"global_constraint": "sakoe_chiba", "sakoe_chiba_radius": radius} if radius else {}
    flat, offsets = dtw.pack(segs)
    ours = dtw.cdist(flat, offsets, centres, radius or 0)
    ref = cdist_dtw(to_time_series_dataset(segs), centres, **params)
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-12)
    assert ours.shape == (40, 5) and np.all(ours > 0)


def test_warping_path_and_barycentre_equal_tslearn():
    rng = np.random.default_rng(1)
    segs, centres = ragged(rng), rng.normal(size=(2, 25, 2))
    for s in segs[:10]:
        ref = np.array(dtw_path(s, centres[0])[0])
        np.testing.assert_array_equal(dtw._path(dtw._accumulated(s, centres[0], 0)), ref)
    flat, offsets = dtw.pack(segs)
    members = np.arange(0, 40, 3)
    ours = dtw.dba(flat, offsets, members, centres[1], 0)
    ref = dtw_barycenter_averaging_petitjean(to_time_series_dataset([segs[m] for m in members]),
                                             init_barycenter=centres[1])
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-12)
    assert not np.allclose(ours, centres[1])  # the update did move the barycentre


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kmeans_equals_tslearn_given_the_same_random_numbers(seed: int):
    segs = three_shapes(np.random.default_rng(3))
    ref = TimeSeriesKMeans(n_clusters=3, metric="dtw", max_iter=10, n_init=1, random_state=seed)
    ref.fit(to_time_series_dataset(segs))
    centres = dtw.fit(segs, 3, 10, None, LegacyRandomState(seed))
    np.testing.assert_allclose(centres, ref.cluster_centers_, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(dtw.predict(segs, centres, None), ref.labels_)
    assert len(set(ref.labels_)) == 3


def test_banded_kmeans_separates_the_shapes():
    segs = three_shapes(np.random.default_rng(4))
    labels = dtw.predict(segs, dtw.fit(segs, 3, 10, 2, np.random.default_rng(0)), 2)
    truth = np.arange(len(segs)) % 3
    # each true shape falls in one cluster and the three clusters differ
    assert all(len(set(labels[truth == c])) == 1 for c in range(3))
    assert len(set(labels)) == 3
