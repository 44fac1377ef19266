"""The vectorised TICC ADMM (erci/causal/tscf/ticc_admm.py) computes what fast-ticc computes."""

from __future__ import annotations

import fast_ticc.admm
import fast_ticc.main_loop
import numpy as np
import pytest
from fast_ticc.admm.front_end import admm_optimize_theta as library_solver

from erci.causal.tscf import ticc_admm
from erci.causal.tscf.segment import ticc_labels


def covariance(rng: np.random.Generator, size: int) -> np.ndarray:
    x = rng.normal(size=(120, size)) @ rng.normal(size=(size, size)) * 0.3
    return np.cov(x.T)


# w = 1 (the default: one block), small blocks with several offsets, and w >= 8 (numpy
# sums 8+ elements pairwise, so the gather order matters), plus a capped iteration count.
@pytest.mark.parametrize(("window", "series", "lam", "max_iter"),
                         [(1, 17, 0.11, 1000), (3, 4, 0.11, 1000), (2, 6, 0.3, 1000), (9, 2, 0.05, 1000),
                          (1, 17, 0.01, 7)])
def test_solver_returns_fast_ticcs_iterate(window: int, series: int, lam: float, max_iter: int):
    s = covariance(np.random.default_rng(window * 100 + series), window * series)
    ours = ticc_admm.solve(s, lam, window, series, max_iterations=max_iter)
    theirs = library_solver(s, lam, window, series, max_iterations=max_iter).theta
    np.testing.assert_array_equal(ours, theirs)
    # the sparsity penalty changes the answer, so the Z step (where it enters) is exercised
    unpenalised = ticc_admm.solve(s, 0.0, window, series, max_iterations=max_iter)
    assert np.abs(ours - unpenalised).max() > 1e-3


def test_cases_it_does_not_cover_go_to_the_library():
    s = covariance(np.random.default_rng(0), 6)
    lam = np.full((6, 6), 0.1)
    lam[0, 1] = lam[1, 0] = 0.5
    ours = ticc_admm.admm_optimize_theta(s, lam, 2, 3).theta
    np.testing.assert_array_equal(ours, library_solver(s, lam, 2, 3).theta)


def regimes(rng: np.random.Generator, n_episodes: int, d: int) -> list[np.ndarray]:
    """Smooth d-dimensional actions with switching intents, standardised (as the pipeline does)."""
    out = []
    for _ in range(n_episodes):
        a, intent, acts = np.zeros(d), rng.uniform(-1, 1, d), []
        for _ in range(int(rng.integers(20, 45))):
            if rng.random() < 0.08:
                intent = rng.uniform(-1, 1, d)
            a = np.clip(0.8 * a + 0.2 * intent + 0.05 * rng.normal(size=d), -1, 1)
            acts.append(a.copy())
        out.append(np.array(acts))
    stacked = np.concatenate(out)
    return [(s - stacked.mean(0)) / stacked.std(0) for s in out]


@pytest.mark.parametrize(("d", "window"), [(17, 1), (3, 2)])
def test_ticc_labels_equal_the_librarys(d: int, window: int):
    series = regimes(np.random.default_rng(d), 12, d)
    ours = ticc_labels(series, window, 4, 0.11, 2.0, 100, seed=5, admm="vectorised")
    assert fast_ticc.admm.admm_optimize_theta is library_solver  # restored after the call
    theirs = ticc_labels(series, window, 4, 0.11, 2.0, 100, seed=5, admm="fast_ticc")
    for a, b in zip(ours, theirs, strict=True):
        np.testing.assert_array_equal(a, b)
    assert len(np.unique(np.concatenate(ours))) >= 2


def test_patch_is_undone_when_ticc_fails():
    pool_factory = fast_ticc.main_loop._init_task_pool
    with pytest.raises(ZeroDivisionError), ticc_admm.fast_admm():
        assert fast_ticc.admm.admm_optimize_theta is ticc_admm.admm_optimize_theta
        raise ZeroDivisionError
    assert fast_ticc.admm.admm_optimize_theta is library_solver
    assert fast_ticc.main_loop._init_task_pool is pool_factory
