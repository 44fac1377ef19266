"""Multivariate time-series representation: TICC, then DTW k-means -> TSCFs.

Stage 1 (TICC, Hallac et al. 2017, via fast-ticc) clusters every action of every episode
into K clusters with one shared vocabulary; segments are maximal runs of one label inside
an episode. Stage 2 (DTW k-means: tslearn's algorithm, on the compiled kernels of
:mod:`erci.causal.tscf.dtw` by default) clusters the variable-length segments into K'
time-series causal factors (TSCFs). A transition's TSCF is its segment's TSCF. TSCFs are
numbered F1..FK' in the order they tend to occur within episodes.
"""

from __future__ import annotations

import contextlib
import functools
import io
import logging
import random
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

log = logging.getLogger(__name__)


@dataclass
class Segment:
    episode: int  # position in the episode list
    start: int
    stop: int  # exclusive
    ticc_label: int
    tscf: int = -1


@dataclass
class TSCFs:
    """Result of the two-stage representation."""

    labels: list[np.ndarray]  # TSCF id (0-based, temporal order) of every step, per episode
    segments: list[Segment]
    n_tscf: int
    centroids: list[np.ndarray]  # one (length, d) array per TSCF
    ticc_labels: list[np.ndarray]
    timings: dict[str, float] = field(default_factory=dict)

    def presence(self) -> np.ndarray:
        """Binary matrix X[e, i] = 1 when TSCF i occurs in episode e."""
        x = np.zeros((len(self.labels), self.n_tscf), dtype=np.float64)
        for e, lab in enumerate(self.labels):
            x[e, np.unique(lab)] = 1.0
        return x

    def first_occurrence(self) -> np.ndarray:
        """Normalised position (0..1) of each TSCF's first step per episode; NaN if absent."""
        first = np.full((len(self.labels), self.n_tscf), np.nan)
        for e, lab in enumerate(self.labels):
            n = max(len(lab) - 1, 1)
            for i in np.unique(lab):
                first[e, i] = np.argmax(lab == i) / n
        return first


def quiet_libraries() -> None:
    """fast-ticc logs every iteration at INFO; keep training logs readable."""
    for name in ("fast_ticc", "numba"):
        logging.getLogger(name).setLevel(logging.WARNING)


def fill_unlabelled(labels: np.ndarray) -> np.ndarray:
    """fast-ticc labels the last w-1 points of a series -1: give them a neighbour's label."""
    lab = np.asarray(labels, dtype=np.int64).copy()
    valid = np.flatnonzero(lab >= 0)
    if valid.size == 0:
        return np.zeros_like(lab)
    # forward fill, then back fill the head
    idx = np.where(lab >= 0, np.arange(lab.size), -1)
    np.maximum.accumulate(idx, out=idx)
    lab = np.where(idx >= 0, lab[np.maximum(idx, 0)], lab[valid[0]])
    return lab


def segments_of(labels: list[np.ndarray]) -> list[Segment]:
    out = []
    for e, lab in enumerate(labels):
        cuts = np.flatnonzero(np.diff(lab)) + 1
        starts = np.r_[0, cuts]
        stops = np.r_[cuts, lab.size]
        out += [Segment(e, int(a), int(b), int(lab[a])) for a, b in zip(starts, stops, strict=True)]
    return out


@contextlib.contextmanager
def seeded_global_rngs(seed: int) -> Iterator[None]:
    """fast-ticc draws from numpy's and Python's global RNGs (its GMM initialisation and
    cluster repair): seed them for this call and restore them afterwards, so an analysis
    is reproducible and the training run's own RNG streams are untouched."""
    np_state, py_state = np.random.get_state(), random.getstate()
    np.random.seed(seed % 2**32)
    random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(np_state)
        random.setstate(py_state)


@functools.cache
def cache_fast_ticc_kernels() -> int:
    """Turn on numba's on-disk cache for fast-ticc's jitted kernels (it does not ask for one).

    Without it every process recompiles them on its first refresh (~3.5 s, more beside a
    busy core); with it later processes load the machine code (~0.1 s). ``enable_caching``
    is numba's own switch behind ``@njit(cache=True)``; it must run before the first call
    (hence once per process). Returns how many kernels were switched.
    """
    import fast_ticc.cluster_label_assignment
    import fast_ticc.likelihood
    from numba.core.registry import CPUDispatcher

    n = 0
    for mod in (fast_ticc.likelihood, fast_ticc.cluster_label_assignment):
        for obj in vars(mod).values():
            if isinstance(obj, CPUDispatcher):
                obj.enable_caching()
                n += 1
    return n


def ticc_labels(series: list[np.ndarray], window: int, clusters: int, sparsity: float, switch_cost: float,
                max_iter: int, seed: int = 0, admm: str = "vectorised") -> list[np.ndarray]:
    """Stage 1: joint TICC labels (one shared vocabulary) for every step of every series.

    ``admm="vectorised"`` runs fast-ticc with the solver of :mod:`erci.causal.tscf.ticc_admm`
    (same iterates, no per-element Python loop, no process pool); ``"fast_ticc"`` runs
    the library untouched.
    """
    import fast_ticc

    from erci.causal.tscf.ticc_admm import fast_admm

    quiet_libraries()
    cache_fast_ticc_kernels()
    total = sum(len(s) for s in series)
    solver = fast_admm() if admm == "vectorised" else contextlib.nullcontext()
    # fast-ticc prints its arguments to stdout; keep the caller's output clean.
    with contextlib.redirect_stdout(io.StringIO()), seeded_global_rngs(seed), solver:
        result = fast_ticc.ticc_joint_labels(
            series, window_size=window, num_clusters=clusters, sparsity_weight=sparsity,
            label_switching_cost=switch_cost, iteration_limit=max_iter,
            min_cluster_size=max(2, min(20, total // (4 * clusters))), num_processors=1)
    return [fill_unlabelled(np.asarray(lab)) for lab in result.point_labels]


def dtw_kmeans(segs: list[np.ndarray], k: int, max_iter: int, max_fit: int, radius: int | None,
               rng: np.random.Generator, impl: str = "numba") -> tuple[np.ndarray, list[np.ndarray]]:
    """Stage 2: DTW k-means over variable-length segments.

    Centroids are fitted on at most ``max_fit`` randomly chosen segments, then every
    segment is assigned to its nearest centroid. ``radius`` bands the DTW (Sakoe-Chiba)
    when set. ``impl="numba"`` runs tslearn's algorithm on compiled kernels
    (:mod:`erci.causal.tscf.dtw`); ``impl="tslearn"`` runs tslearn's estimator.
    """
    k = min(k, len(segs))
    fit_idx = np.arange(len(segs))
    if len(segs) > max_fit:
        fit_idx = np.sort(rng.choice(len(segs), size=max_fit, replace=False))
    if impl == "numba":
        from erci.causal.tscf import dtw

        centres = dtw.fit([segs[i] for i in fit_idx], k, max_iter, radius, rng)
        return np.asarray(dtw.predict(segs, centres, radius), dtype=np.int64), list(centres)
    with warnings.catch_warnings():  # tslearn warns at import that optional h5py is absent
        warnings.filterwarnings("ignore", message="h5py not installed")
        from tslearn.clustering import TimeSeriesKMeans
        from tslearn.utils import to_time_series_dataset

    params = {"global_constraint": "sakoe_chiba", "sakoe_chiba_radius": radius} if radius else None
    model = TimeSeriesKMeans(n_clusters=k, metric="dtw", max_iter=max_iter, metric_params=params,
                             random_state=int(rng.integers(2**31 - 1)), n_init=1)
    model.fit(to_time_series_dataset([segs[i] for i in fit_idx]))
    assign = model.predict(to_time_series_dataset(segs))
    centroids = []
    for c in model.cluster_centers_:
        c = np.asarray(c)
        centroids.append(c[~np.isnan(c).any(axis=1)])
    return np.asarray(assign, dtype=np.int64), centroids


def standardised(series: list[np.ndarray]) -> list[np.ndarray]:
    """Each action dimension scaled to mean 0, std 1 over all series (constant ones left
    unscaled), as TICC gets them."""
    stacked = np.concatenate(series)
    mu, sd = stacked.mean(0), stacked.std(0)
    sd[sd < 1e-8] = 1.0
    return [(s - mu) / sd for s in series]


def extract_tscfs(series: list[np.ndarray], *, window: int = 1, clusters: int = 4, sparsity: float = 0.11,
                  switch_cost: float = 2.0, ticc_max_iter: int = 100, ticc_admm: str = "vectorised",
                  n_tscf: int = 6, dtw_max_iter: int = 10,
                  dtw_max_fit: int = 200, dtw_radius: int | None = None, dtw_impl: str = "numba",
                  standardise: bool = True, rng: np.random.Generator | None = None) -> TSCFs:
    """Both stages over a list of (n_e, d) action arrays; TSCFs in temporal order."""
    rng = rng if rng is not None else np.random.default_rng(0)
    series = [np.asarray(s, dtype=np.float64).reshape(len(s), -1) for s in series]
    if standardise:
        series = standardised(series)
    t0 = time.perf_counter()
    ticc = ticc_labels(series, window, clusters, sparsity, switch_cost, ticc_max_iter,
                       seed=int(rng.integers(2**31 - 1)), admm=ticc_admm)
    t1 = time.perf_counter()
    segs = segments_of(ticc)
    assign, centroids = dtw_kmeans([series[s.episode][s.start:s.stop] for s in segs], n_tscf, dtw_max_iter,
                                   dtw_max_fit, dtw_radius, rng, dtw_impl)
    t2 = time.perf_counter()
    k = len(centroids)
    # Number TSCFs in temporal order: by the mean (over the episodes where a TSCF occurs)
    # of the normalised position of its first step in the episode.
    first: list[list[float]] = [[] for _ in range(k)]
    seen: set[tuple[int, int]] = set()
    for seg, a in zip(segs, assign, strict=True):  # segments are in episode, then time order
        if (seg.episode, int(a)) not in seen:
            seen.add((seg.episode, int(a)))
            first[int(a)].append(seg.start / max(len(series[seg.episode]) - 1, 1))
    mean_first = np.array([np.mean(f) if f else np.inf for f in first])
    order = np.argsort(mean_first, kind="stable")
    rank = np.empty(k, dtype=np.int64)
    rank[order] = np.arange(k)
    used = sorted({int(rank[a]) for a in assign})
    compact = {old: new for new, old in enumerate(used)}  # drop clusters no segment uses
    labels = [np.zeros(len(s), dtype=np.int64) for s in series]
    for seg, a in zip(segs, assign, strict=True):
        seg.tscf = compact[int(rank[a])]
        labels[seg.episode][seg.start:seg.stop] = seg.tscf
    cents = [centroids[int(order[r])] for r in used]
    return TSCFs(labels, segs, len(used), cents, ticc, {"ticc_s": t1 - t0, "dtw_kmeans_s": t2 - t1})
