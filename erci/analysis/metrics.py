"""The paper's training-performance metrics, computed from one run's episode returns.

Over the training returns G_1..G_N with a trailing moving average MA of window w
(default 10, full windows only; a run shorter than w uses one window of all episodes):

- AS  (average score)            = mean(G_1..G_N)
- BS  (best score)               = max_t MA_t
- SAS (step of average score)    = first episode t (1-based) with MA_t >= AS; NaN if MA
  never reaches AS. Also reported in environment steps (the env-step count at the end of
  that episode). Lower is better.
- ACS (average cumulative score) = sum_t mean(G_1..G_t)

This module imports no torch and no environment.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class RunMetrics:
    AS: float
    BS: float
    SAS: float
    SAS_steps: float
    ACS: float
    episodes: int

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


METRICS = ("AS", "BS", "SAS", "ACS")
HIGHER_IS_BETTER = {"AS": True, "BS": True, "SAS": False, "ACS": True}


def moving_average(returns: np.ndarray, window: int = 10) -> np.ndarray:
    """Trailing mean over full windows: MA_t for t = w..N (length N - w + 1)."""
    g = np.asarray(returns, dtype=np.float64)
    if g.size == 0:
        raise ValueError("no episodes")
    w = min(window, g.size)
    c = np.cumsum(np.r_[0.0, g])
    return (c[w:] - c[:-w]) / w


def compute(returns: np.ndarray, env_steps: np.ndarray | None = None, window: int = 10) -> RunMetrics:
    g = np.asarray(returns, dtype=np.float64)
    if g.size == 0:
        raise ValueError("no episodes")
    if not np.all(np.isfinite(g)):
        raise ValueError("returns contain NaN or inf")
    avg = float(g.mean())
    ma = moving_average(g, window)
    w = g.size - ma.size + 1  # the episode (1-based) at which the first full window ends
    reached = np.flatnonzero(ma >= avg - 1e-12 * max(1.0, abs(avg)))
    sas = float(reached[0] + w) if reached.size else float("nan")
    sas_steps = float("nan")
    if reached.size and env_steps is not None:
        sas_steps = float(np.asarray(env_steps)[int(sas) - 1])
    acs = float(np.sum(np.cumsum(g) / np.arange(1, g.size + 1)))
    return RunMetrics(avg, float(ma.max()), sas, sas_steps, acs, int(g.size))
