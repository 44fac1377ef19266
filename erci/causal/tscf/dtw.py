"""DTW k-means over variable-length segments, compiled once per machine.

This is the algorithm of tslearn's ``TimeSeriesKMeans(metric="dtw", init="k-means++")``
-- k-means++ seeding with DTW distances, centroids resampled to the longest segment's
length, Lloyd iterations that assign by DTW and update each centroid by Petitjean's DTW
barycentre averaging (DBA: at most 30 steps, tolerance 1e-5), a restart on an empty
cluster, stop when the inertia changes by less than 1e-6 -- with the per-pair work in
numba kernels compiled with ``cache=True``.

Why not call tslearn directly: on NaN-padded variable-length data tslearn strips the
padding of every series in Python before every DTW call (``_ts_size`` scans rows one by
one), so a 50-episode refresh spent 3.3 s in DTW k-means, ~90 % of it in that scan, and
its kernels are recompiled (~12 s) in every process. Here the segments are packed once
into one flat array with offsets and every distance matrix or barycentre step is one
compiled call. ``tests/test_dtw.py`` checks the kernels against tslearn's ``cdist_dtw``,
``dtw_path`` and ``dtw_barycenter_averaging_petitjean``; ``causal.dtw_impl=tslearn``
runs tslearn's estimator itself.
"""

from __future__ import annotations

import logging

import numpy as np
from numba import njit

log = logging.getLogger(__name__)

DBA_MAX_ITER = 30  # tslearn's defaults for the DBA update inside TimeSeriesKMeans
DBA_TOL = 1e-5
KMEANS_TOL = 1e-6
MAX_ATTEMPTS = 10  # tslearn: max(n_init, 10) initialisations when a cluster empties


@njit(cache=True, nogil=True)
def _mask(l1: int, l2: int, radius: int) -> np.ndarray:
    """Sakoe-Chiba band as tslearn defines it for unequal lengths; radius < 1: no band."""
    if radius < 1:
        return np.ones((l1, l2), dtype=np.bool_)
    mask = np.zeros((l1, l2), dtype=np.bool_)
    if l1 > l2:
        width = l1 - l2 + radius
        for i in range(l2):
            mask[max(0, i - radius):min(l1, i + width) + 1, i] = True
    else:
        width = l2 - l1 + radius
        for i in range(l1):
            mask[i, max(0, i - radius):min(l2, i + width) + 1] = True
    return mask


@njit(cache=True, nogil=True)
def _accumulated(s1: np.ndarray, s2: np.ndarray, radius: int) -> np.ndarray:
    """Accumulated squared-Euclidean DTW cost; cell (i, j) aligns s1[:i+1] with s2[:j+1]."""
    l1, l2 = s1.shape[0], s2.shape[0]
    mask = _mask(l1, l2, radius)
    acc = np.full((l1 + 1, l2 + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(l1):
        for j in range(l2):
            if mask[i, j]:
                dist = 0.0
                for k in range(s1.shape[1]):
                    diff = s1[i, k] - s2[j, k]
                    dist += diff * diff
                acc[i + 1, j + 1] = dist + min(acc[i, j + 1], acc[i + 1, j], acc[i, j])
    return acc[1:, 1:]


@njit(cache=True, nogil=True)
def _path(acc: np.ndarray) -> np.ndarray:
    """Optimal warping path, (n_pairs, 2), from the start; ties prefer diagonal, then up."""
    i, j = acc.shape[0] - 1, acc.shape[1] - 1
    out = np.empty((acc.shape[0] + acc.shape[1], 2), dtype=np.int64)
    n = 0
    out[n, 0], out[n, 1] = i, j
    n += 1
    while i > 0 or j > 0:
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            diag, up, left = acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1]
            if diag <= up and diag <= left:
                i -= 1
                j -= 1
            elif up <= left:
                i -= 1
            else:
                j -= 1
        out[n, 0], out[n, 1] = i, j
        n += 1
    return out[:n][::-1]


@njit(cache=True, nogil=True)
def cdist(flat: np.ndarray, offsets: np.ndarray, centres: np.ndarray, radius: int) -> np.ndarray:
    """DTW distance of every packed series (rows offsets[i]:offsets[i+1] of flat) to every centre."""
    n, k = offsets.shape[0] - 1, centres.shape[0]
    out = np.empty((n, k))
    for i in range(n):
        s = flat[offsets[i]:offsets[i + 1]]
        for c in range(k):
            out[i, c] = np.sqrt(_accumulated(s, centres[c], radius)[-1, -1])
    return out


@njit(cache=True, nogil=True)
def _dba_step(flat: np.ndarray, offsets: np.ndarray, members: np.ndarray, bary: np.ndarray,
              radius: int) -> tuple[np.ndarray, float]:
    """One Petitjean DBA step: each barycentre point becomes the mean of the points aligned to it."""
    total = np.zeros_like(bary)
    count = np.zeros(bary.shape[0])
    cost = 0.0
    for m in members:
        s = flat[offsets[m]:offsets[m + 1]]
        acc = _accumulated(s, bary, radius)
        cost += acc[-1, -1]
        path = _path(acc)
        for p in range(path.shape[0]):
            total[path[p, 1]] += s[path[p, 0]]
            count[path[p, 1]] += 1.0
    for t in range(bary.shape[0]):
        total[t] /= count[t]
    return total, cost / members.shape[0]


def pack(segments: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate (n_i, d) segments into one float64 array plus row offsets."""
    lengths = np.array([len(s) for s in segments], dtype=np.int64)
    offsets = np.r_[0, np.cumsum(lengths)].astype(np.int64)
    return np.ascontiguousarray(np.concatenate(segments), dtype=np.float64), offsets


def resample(series: np.ndarray, size: int) -> np.ndarray:
    """Linear resampling to ``size`` points (tslearn's TimeSeriesResampler)."""
    src = np.linspace(0.0, 1.0, len(series))
    dst = np.linspace(0.0, 1.0, size)
    return np.stack([np.interp(dst, src, series[:, k]) for k in range(series.shape[1])], axis=1)


def dba(flat: np.ndarray, offsets: np.ndarray, members: np.ndarray, init: np.ndarray, radius: int,
        max_iter: int = DBA_MAX_ITER, tol: float = DBA_TOL) -> np.ndarray:
    """DTW barycentre of the member series, started from ``init`` (keeps its length)."""
    bary, prev = np.ascontiguousarray(init, dtype=np.float64), np.inf
    for _ in range(max_iter):
        new, cost = _dba_step(flat, offsets, members, bary, radius)
        if cost > prev:  # tslearn stops (with a warning) and keeps this step's barycentre too
            return new
        bary = new
        if abs(prev - cost) < tol:
            break
        prev = cost
    return bary


def _kmeans_pp(flat: np.ndarray, offsets: np.ndarray, k: int, radius: int, rng: np.random.Generator) -> list[int]:
    """k-means++ seeding with squared DTW distances and 2 + log(k) greedy local trials."""
    n = offsets.size - 1
    trials = 2 + int(np.log(k))
    series = [flat[offsets[i]:offsets[i + 1]] for i in range(n)]
    chosen = [int(rng.integers(n))]
    closest = cdist(flat, offsets, series[chosen[0]][None], radius)[:, 0] ** 2
    pot = closest.sum()
    for _ in range(1, k):
        cand = np.searchsorted(np.cumsum(closest), rng.random(trials) * pot)
        cand = np.minimum(cand, n - 1)
        d2 = np.stack([cdist(flat, offsets, series[c][None], radius)[:, 0] ** 2 for c in cand])
        d2 = np.minimum(closest[None], d2)
        best = int(np.argmin(d2.sum(axis=1)))
        chosen.append(int(cand[best]))
        closest, pot = d2[best], d2[best].sum()
    return chosen


def fit(segments: list[np.ndarray], k: int, max_iter: int, radius: int | None,
        rng: np.random.Generator) -> np.ndarray:
    """Fit k DTW-k-means centroids, (k, longest segment length, d)."""
    flat, offsets = pack(segments)
    size = int(np.max(np.diff(offsets)))
    r = int(radius or 0)
    centres = None
    for attempt in range(MAX_ATTEMPTS):
        seeds = _kmeans_pp(flat, offsets, k, r, rng)
        centres = np.stack([resample(segments[i], size) for i in seeds])
        prev, empty = np.inf, False
        for _ in range(max_iter):
            dist = cdist(flat, offsets, centres, r)
            assign = dist.argmin(axis=1)
            if np.unique(assign).size < k:
                empty = True
                break
            inertia = float(np.mean(dist[np.arange(len(assign)), assign] ** 2))
            for c in range(k):
                centres[c] = dba(flat, offsets, np.flatnonzero(assign == c), centres[c], r)
            if abs(prev - inertia) < KMEANS_TOL:
                break
            prev = inertia
        if not empty:
            return centres
        log.debug("DTW k-means: a cluster emptied (attempt %d), reseeding", attempt + 1)
    log.warning("DTW k-means: a cluster stayed empty after %d initialisations; fewer TSCFs this refresh",
                MAX_ATTEMPTS)
    return centres


def predict(segments: list[np.ndarray], centres: np.ndarray, radius: int | None) -> np.ndarray:
    """Index of the nearest centroid (DTW) of every segment."""
    flat, offsets = pack(segments)
    return cdist(flat, offsets, np.ascontiguousarray(centres), int(radius or 0)).argmin(axis=1)
