"""The verdict's statistics over seeds: P(A > B), the IQM, relative change, and their
95 % percentile stratified-bootstrap intervals (each arm's runs resampled with replacement
within each environment, independently per arm), plus the wording rule.

Shared by erci.analysis.verdict (the claims), erci.analysis.power (how much a claim
could see) and the readings; kept apart so that none of them imports another's CLI.
"""

from __future__ import annotations

import zlib

import numpy as np

LEVEL = 0.95
DEFAULT_REPS = 10_000
OUTCOMES = ("reproduced", "not reproduced at this scale", "contradicted")


def stream(seed: int, *key: object) -> np.random.Generator:
    """A bootstrap's own random stream, named by what it resamples (the statistic, the two
    arms, the environments of the scope): an interval then depends only on its own runs,
    never on which other rows a file computes beside it or in which order, so the same
    comparison gives the same interval in every file (and a one-environment 'all' row equals
    that environment's row)."""
    return np.random.default_rng([seed, zlib.crc32("|".join(map(str, key)).encode())])


def probability_of_improvement(a: np.ndarray, b: np.ndarray) -> float:
    """P(a random element of ``a`` > a random element of ``b``), ties counted 1/2."""
    x, y = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if x.size == 0 or y.size == 0:
        raise ValueError("probability_of_improvement needs at least one score per arm")
    diff = x[:, None] - y[None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean after dropping floor(N/4) scores at each end."""
    v = np.sort(np.asarray(scores, dtype=float).ravel())
    if v.size == 0:
        raise ValueError("iqm of no scores")
    cut = v.size // 4
    return float(v[cut:v.size - cut].mean())


def _resample(values: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """``reps`` bootstrap resamples of one arm in one environment, shape (reps, n)."""
    return values[rng.integers(0, values.size, size=(reps, values.size))]


def poi_draws(a: list[np.ndarray], b: list[np.ndarray], rng: np.random.Generator,
              reps: int = DEFAULT_REPS) -> tuple[float, np.ndarray]:
    """P(A > B) averaged over environments (``a[j]``, ``b[j]``: the runs' scores in
    environment j) and its stratified-bootstrap draws: each arm resampled with
    replacement within each environment, independently of the other arm."""
    a, b = [np.asarray(x, float) for x in a], [np.asarray(y, float) for y in b]
    point = float(np.mean([probability_of_improvement(x, y) for x, y in zip(a, b, strict=True)]))
    draws = np.zeros(reps)
    for x, y in zip(a, b, strict=True):
        xs, ys = _resample(x, rng, reps), _resample(y, rng, reps)
        diff = xs[:, :, None] - ys[:, None, :]
        draws += ((diff > 0).sum((1, 2)) + 0.5 * (diff == 0).sum((1, 2))) / (x.size * y.size)
    return point, draws / len(a)


def stratified_poi(a: list[np.ndarray], b: list[np.ndarray], rng: np.random.Generator,
                   reps: int = DEFAULT_REPS) -> tuple[float, float, float]:
    """P(A > B) averaged over environments and its 95 % stratified-bootstrap interval."""
    point, draws = poi_draws(a, b, rng, reps)
    return point, *_interval(draws)


def stratified_iqm(groups: list[np.ndarray], rng: np.random.Generator,
                   reps: int = DEFAULT_REPS) -> tuple[float, np.ndarray]:
    """IQM of the pooled scores of all environments (``groups[j]``: environment j) and
    its bootstrap draws (runs resampled within each environment)."""
    pooled = np.concatenate([_resample(np.asarray(g, float), rng, reps) for g in groups], axis=1)
    pooled.sort(axis=1)
    cut = pooled.shape[1] // 4
    return iqm(np.concatenate(groups)), pooled[:, cut:pooled.shape[1] - cut].mean(axis=1)


def stratified_relative_change(a: list[np.ndarray], b: list[np.ndarray], rng: np.random.Generator,
                               reps: int = DEFAULT_REPS) -> tuple[float, float, float]:
    """Mean over environments of 100 * (mean A - mean B) / |mean B| and its interval.
    Environments whose base mean is 0 (in the data or in a resample) are left out of that mean."""
    def change(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(y != 0, 100.0 * (x - y) / np.abs(y), np.nan)

    point = change(np.array([np.mean(x) for x in a]), np.array([np.mean(y) for y in b]))
    draws = np.stack([change(_resample(np.asarray(x, float), rng, reps).mean(1),
                             _resample(np.asarray(y, float), rng, reps).mean(1)) for x, y in zip(a, b, strict=True)])
    ok = np.isfinite(draws).any(axis=0)
    est = np.nanmean(draws[:, ok], axis=0) if ok.any() else np.array([np.nan])
    return (float(np.nanmean(point)) if np.isfinite(point).any() else float("nan")), *_interval(est)


def _interval(draws: np.ndarray) -> tuple[float, float]:
    tail = 100 * (1 - LEVEL) / 2
    d = np.asarray(draws, float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return float("nan"), float("nan")
    return float(np.percentile(d, tail)), float(np.percentile(d, 100 - tail))


def outcome(lo: float, hi: float, min_seeds_met: bool) -> str:
    """The wording rule (module docstring) applied to the CI of P(A > B)."""
    if not min_seeds_met or not (np.isfinite(lo) and np.isfinite(hi)):
        return OUTCOMES[1]
    if lo > 0.5:
        return OUTCOMES[0]
    if hi < 0.5:
        return OUTCOMES[2]
    return OUTCOMES[1]
