"""TICC's graphical-lasso ADMM (fast-ticc's solver) without its per-element Python loop.

fast-ticc solves each cluster's Toeplitz graphical lasso (TICC paper, Sec. 4.2) with an
ADMM whose Z step visits every unique value of the block-Toeplitz matrix in Python
(``w * d^2 / 2`` calls per iteration, up to 1,000 iterations, for every cluster and
every TICC iteration), and it runs the solver in a ``multiprocessing.Pool`` created
anew for every TICC call, even with one process. On Humanoid's 17-D actions that loop
is most of a causal refresh (5-28 s per refresh in the quick sweep).

:func:`admm_optimize_theta` is the same solver, step for step and in the same
compressed upper-triangle layout: the X step is fast-ticc's proximal operator
(``eigh``), the Z step soft-thresholds all unique values of one block offset at once
(sums gathered in the library's order), the convergence test uses the same norms. It
returns the same iterate; ``tests/test_ticc_admm.py`` compares it with fast-ticc's
solver and whole TICC runs with both. :func:`fast_admm` routes fast-ticc to it (and to
an in-process task pool) for the duration of a call; ``causal.ticc_admm=fast_ticc``
keeps the library's own solver.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Iterator
from typing import Any

import numpy as np


@functools.cache
def _toeplitz_groups(window: int, n_series: int) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, np.ndarray]]:
    """Compressed-layout positions of every unique value, one (n_unique, w - b) array per
    block offset b, rows in fast-ticc's (row, col) order and columns in its block order;
    plus the upper-triangle indices of the NW x NW matrix."""
    size = window * n_series
    iu = np.triu_indices(size)
    position = np.full((size, size), -1, dtype=np.int64)
    position[iu] = np.arange(iu[0].size)
    groups = []
    for b in range(window):
        rows, cols = [], []
        for r in range(n_series):
            for c in range(r if b == 0 else 0, n_series):
                rows.append([i * n_series + r for i in range(window - b)])
                cols.append([(b + i) * n_series + c for i in range(window - b)])
        groups.append(np.ascontiguousarray(position[np.array(rows), np.array(cols)]))
    return tuple(groups), iu


def _reinflate(compressed: np.ndarray, iu: tuple[np.ndarray, np.ndarray], size: int) -> np.ndarray:
    # The library builds (U + U^T) - diag(U); every entry of that is exactly an entry of
    # the compressed vector, so placing it twice gives the same matrix.
    full = np.empty((size, size))
    full[iu] = compressed
    full[iu[1], iu[0]] = compressed
    return full


def _soft_threshold(point_sums: np.ndarray, lambda_sum: float, rho_times_r: float) -> np.ndarray:
    """Eq. (9) of the TICC paper for a vector of unique values: fast-ticc's three branches
    in one expression ((s + l) / r = -((|s| - l) / r) exactly for s < -l; only the sign of
    a zero can differ, which no later step can see)."""
    return np.copysign(np.maximum(np.abs(point_sums) - lambda_sum, 0.0) / rho_times_r, point_sums)


def solve(empirical_covariance: np.ndarray, sparsity_weight: float, window_size: int, num_data_series: int,
          rho: float = 1.0, max_iterations: int = 1000, absolute_tolerance: float = 1e-6,
          relative_tolerance: float = 1e-6) -> np.ndarray:
    """One cluster's precision matrix in fast-ticc's compressed upper-triangle layout."""
    groups, iu = _toeplitz_groups(window_size, num_data_series)
    size = window_size * num_data_series
    m = iu[0].size
    x, z, u = np.zeros(m), np.zeros(m), np.zeros(m)
    absolute_term = math.sqrt(m) * absolute_tolerance + 0.0001

    def norm(v: np.ndarray) -> float:  # np.linalg.norm of a 1-D array, without its dispatch
        return math.sqrt(v.dot(v))

    for iteration in range(max_iterations):
        z_old = z
        # X step: fast-ticc's proximal operator, same expression order.
        d, q = np.linalg.eigh(rho * _reinflate(z - u, iu, size) - empirical_covariance)
        determinant = np.square(d) + (4 * rho) * np.ones(d.shape)
        # q @ diag(v) @ q.T in the library; q * v is the same product (the other terms are
        # exact zeros) without a matmul.
        theta = (1 / (2 * rho)) * ((q * (d + np.sqrt(determinant))) @ q.T)
        x = theta[iu]
        # Z step: all unique values of block offset b at once.
        theta_plus_u = x + u
        z = np.zeros(m)
        for b, idx in enumerate(groups):
            occurrences = window_size - b
            sums = rho * np.sum(theta_plus_u[idx], axis=1)
            z[idx] = _soft_threshold(sums, sparsity_weight * occurrences, rho * occurrences)[:, None]
        u = u + x - z
        if iteration > 0:
            tolerance_primal = absolute_term + relative_tolerance * max(norm(x), norm(z))
            tolerance_dual = absolute_term + relative_tolerance * norm(rho * u)
            if norm(x - z) <= tolerance_primal and norm(rho * (z - z_old)) <= tolerance_dual:
                break
    return x


def admm_optimize_theta(empirical_covariance: np.ndarray, sparsity_weight: Any, window_size: int,
                        num_data_series: int, rho: float = 1, rho_update: Any = None, max_iterations: int = 1000,
                        absolute_tolerance: float = 1e-6, relative_tolerance: float = 1e-6,
                        verbose: bool = False) -> Any:
    """Drop-in for ``fast_ticc.admm.admm_optimize_theta`` (same arguments and result type).

    Cases this solver does not cover (an adaptive rho, a per-entry sparsity matrix) go to
    the library's own solver, so results never change silently.
    """
    from fast_ticc.admm.front_end import admm_optimize_theta as library_solver
    from fast_ticc.containers import results

    if rho_update is not None or not isinstance(sparsity_weight, float) or verbose:
        return library_solver(empirical_covariance, sparsity_weight, window_size, num_data_series, rho=rho,
                              rho_update=rho_update, max_iterations=max_iterations,
                              absolute_tolerance=absolute_tolerance, relative_tolerance=relative_tolerance,
                              verbose=verbose)
    theta = solve(empirical_covariance, sparsity_weight, window_size, num_data_series, rho=rho,
                  max_iterations=max_iterations, absolute_tolerance=absolute_tolerance,
                  relative_tolerance=relative_tolerance)
    return results.ADMMResult(theta=theta)


class _Done:
    def __init__(self, value: Any) -> None:
        self._value = value

    def get(self, timeout: float | None = None) -> Any:
        return self._value


class InProcessPool:
    """The slice of ``multiprocessing.Pool`` fast-ticc uses, run in the calling process:
    with one process the library's pool only adds a fork and pickling per TICC call."""

    def apply_async(self, func: Any, args: Any = (), kwds: Any = None) -> _Done:
        return _Done(func(*args, **(kwds or {})))

    def close(self) -> None:
        pass

    def join(self) -> None:
        pass


@contextlib.contextmanager
def fast_admm() -> Iterator[None]:
    """Route fast-ticc's ADMM to :func:`admm_optimize_theta` and its task pool to
    :class:`InProcessPool` for the duration of the block (restored afterwards).

    fast-ticc looks both up at call time (``graphical_lasso`` calls
    ``admm.admm_optimize_theta``; ``main_loop._optimize_model`` calls
    ``_init_task_pool``); if a future version moves them, this raises instead of silently
    running something else.
    """
    import fast_ticc.admm
    import fast_ticc.main_loop

    for module, name in ((fast_ticc.admm, "admm_optimize_theta"), (fast_ticc.main_loop, "_init_task_pool")):
        if not hasattr(module, name):
            raise RuntimeError(f"fast-ticc {module.__name__}.{name} not found: this fast-ticc version is not "
                               f"supported by causal.ticc_admm=vectorised; set causal.ticc_admm=fast_ticc")
    saved = fast_ticc.admm.admm_optimize_theta, fast_ticc.main_loop._init_task_pool
    fast_ticc.admm.admm_optimize_theta = admm_optimize_theta
    fast_ticc.main_loop._init_task_pool = lambda num_processes: InProcessPool()
    try:
        yield
    finally:
        fast_ticc.admm.admm_optimize_theta, fast_ticc.main_loop._init_task_pool = saved
