"""Follow TSCFs across refreshes by their centroids.

A refresh renumbers its TSCFs F1..FK' by mean start position, so "F2" in one refresh need
not be the factor called "F2" in the next. To draw a factor's strength over training, each
refresh's TSCFs are matched to the *tracks* of the refreshes before it by centroid shape:
every centroid is resampled to a common length, and the assignment that minimises the
summed distance (Hungarian) joins a TSCF to a track only when it is closer to it than the
refresh's own TSCFs typically are to one another; any other TSCF starts a new track.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

RESAMPLE = 32


def resample(centroid: Any, size: int = RESAMPLE) -> np.ndarray:
    """A (length, dims) centroid linearly resampled to (size, dims), NaN rows dropped."""
    c = np.asarray(centroid, dtype=float)
    c = c.reshape(len(c), -1)
    c = c[np.isfinite(c).all(axis=1)]
    if len(c) == 0:
        return np.full((size, c.shape[1] if c.ndim == 2 else 1), np.nan)
    if len(c) == 1:
        return np.repeat(c, size, axis=0)
    old = np.linspace(0.0, 1.0, len(c))
    new = np.linspace(0.0, 1.0, size)
    return np.stack([np.interp(new, old, c[:, d]) for d in range(c.shape[1])], axis=1)


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape or not (np.isfinite(a).all() and np.isfinite(b).all()):
        return float("inf")
    return float(np.sqrt(np.mean((a - b) ** 2)))


def track_tscfs(records: list[dict[str, Any]]) -> list[dict[str, int]]:
    """Per record, TSCF name -> track id (0, 1, ...; ids in order of first appearance).
    Records without TSCFs (fallbacks) map to {}; a TSCF without a centroid gets a new track."""
    tracks: list[np.ndarray] = []  # the latest centroid of each track
    out: list[dict[str, int]] = []
    for rec in records:
        tscfs = [t for t in (rec.get("tscfs") or []) if "name" in t]
        cents = [resample(t["centroid"]) if t.get("centroid") is not None else None for t in tscfs]
        mapping: dict[str, int] = {}
        have = [i for i, c in enumerate(cents) if c is not None]
        if have and tracks:
            cost = np.array([[_distance(cents[i], tr) for tr in tracks] for i in have])
            pair = [_distance(cents[i], cents[j]) for i in have for j in have if i < j]
            pair = [p for p in pair if np.isfinite(p)]
            threshold = float(np.median(pair)) if pair else float("inf")
            finite = np.where(np.isfinite(cost), cost, 1e12)
            rows, cols = linear_sum_assignment(finite)
            for r, c in zip(rows, cols, strict=True):
                if cost[r, c] <= threshold:
                    mapping[tscfs[have[r]]["name"]] = int(c)
        for i, t in enumerate(tscfs):
            if t["name"] not in mapping:
                tracks.append(cents[i] if cents[i] is not None else np.full((RESAMPLE, 1), np.nan))
                mapping[t["name"]] = len(tracks) - 1
            elif cents[i] is not None:
                tracks[mapping[t["name"]]] = cents[i]
        out.append(mapping)
    return out
