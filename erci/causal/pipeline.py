"""Episodes -> per-transition causal strengths (the whole ERCI module, paper Fig. 1).

1. TSCFs from the episodes' action series (TICC + DTW k-means, ``segment.py``);
2. the binary table X[e, i] = [TSCF i occurs in episode e] with the outcome R = return;
3. GFCI PAG, PAG -> DAG by the paper's rules, do-operator strengths (``analysis.py``);
4. a transition's strength is tau(F -> R) of its TSCF.

Degenerate input never raises: the result then carries ``strengths=None`` and the reason.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from erci.causal.table import TableAnalysis, analyse_table
from erci.causal.tscf.segment import TSCFs, extract_tscfs
from erci.config import CausalConfig

log = logging.getLogger(__name__)
OUTCOME = "R"


@dataclass
class Episode:
    """One episode's action series and return, with the storage slot of each step."""

    actions: np.ndarray
    ret: float
    slots: np.ndarray


@dataclass
class Analysis:
    strengths_by_episode: list[np.ndarray] | None
    record: dict[str, Any]
    tscfs: TSCFs | None = None
    table: TableAnalysis | None = None
    tscf_strength: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.strengths_by_episode is not None


def tscf_name(i: int) -> str:
    return f"F{i + 1}"


def group_episodes(slots: np.ndarray, episode_ids: np.ndarray, steps: np.ndarray, actions: np.ndarray,
                   rewards: np.ndarray) -> list[Episode]:
    """Rebuild episodes (ordered by step) from a set of stored transitions."""
    order = np.lexsort((steps, episode_ids))
    ep_sorted = episode_ids[order]
    cuts = np.flatnonzero(np.diff(ep_sorted)) + 1
    out = []
    for part in np.split(order, cuts):
        out.append(Episode(actions[part], float(rewards[part].sum()), slots[part]))
    return out


def independent_columns(x: np.ndarray, candidates: list[int], outcome: np.ndarray,
                        ) -> tuple[list[int], dict[int, tuple[int, int]]]:
    """Keep presence columns that, with the outcome, have a non-singular correlation matrix.

    With few episodes two TSCFs often occur in exactly the same episodes (or in exactly
    the complementary ones), which makes Fisher-z and BIC fail on a singular matrix. Such a
    column is dropped from discovery and *aliased*: a copy of a kept column gets its
    strength (sign +1), a complement its negated strength (-1); any other collinear column
    gets 0 (sign 0).
    """
    kept: list[int] = []
    aliases: dict[int, tuple[int, int]] = {}
    z = (outcome - outcome.mean()) / outcome.std()
    for i in candidates:
        trial = np.column_stack([x[:, kept + [i]], z])
        centred = trial - trial.mean(0)
        if np.linalg.matrix_rank(centred, tol=1e-8 * np.sqrt(len(x))) == trial.shape[1]:
            kept.append(i)
            continue
        alias = (-1, 0)
        for j in kept:
            if np.array_equal(x[:, i], x[:, j]):
                alias = (j, 1)
            elif np.array_equal(x[:, i], 1 - x[:, j]):
                alias = (j, -1)
        aliases[i] = alias
    return kept, aliases


def causal_config(params: CausalConfig | Mapping[str, Any]) -> CausalConfig:
    """The analysis' knobs as :class:`erci.config.CausalConfig`, the one place their
    defaults are defined: a mapping's missing keys take the dataclass' defaults, and a key
    the dataclass does not define is refused by name (a misspelt knob would otherwise be
    ignored without a word)."""
    if isinstance(params, CausalConfig):
        return params
    if not isinstance(params, Mapping):
        raise TypeError(f"causal parameters must be a CausalConfig or a mapping, got {type(params).__name__}")
    known = {f.name for f in dataclasses.fields(CausalConfig)}
    unknown = sorted(k for k in params if k not in known)
    if unknown:
        raise ValueError(f"invalid config key 'causal.{unknown[0]}': not a field of CausalConfig"
                         + (f" (also unknown: {', '.join(unknown[1:])})" if len(unknown) > 1 else ""))
    return CausalConfig(**params)


def analyse_episodes(episodes: list[Episode], params: CausalConfig | Mapping[str, Any],
                     rng: np.random.Generator) -> Analysis:
    """The full analysis; never raises for degenerate data (returns the reason instead).

    ``params`` is a :class:`~erci.config.CausalConfig` (or a mapping of some of its fields,
    the rest at their defaults, as :func:`causal_config` reads it)."""
    c = causal_config(params)
    t_start = time.perf_counter()
    record: dict[str, Any] = {"n_episodes": len(episodes), "n_transitions": int(sum(len(e.slots) for e in episodes))}
    returns = np.array([e.ret for e in episodes])
    min_eps = int(c.min_episodes)

    def fail(reason: str, **extra: Any) -> Analysis:
        record.update(extra)
        record["fallback"] = reason
        record["timings"] = {**record.get("timings", {}), "total_s": time.perf_counter() - t_start}
        log.warning("causal analysis fell back (previous weights kept): %s", reason)
        return Analysis(None, record)

    if len(episodes) < min_eps:
        return fail(f"only {len(episodes)} episodes (causal.min_episodes = {min_eps})")
    if np.ptp(returns) < 1e-9:
        return fail("all episode returns are equal: nothing to explain")
    actions = [e.actions for e in episodes]
    if np.ptp(np.concatenate(actions), axis=0).max() < 1e-9:
        return fail("actions are constant: no time-series structure to segment")
    try:
        tscfs = extract_tscfs(
            actions, window=c.ticc_window, clusters=c.ticc_clusters,
            sparsity=c.ticc_sparsity, switch_cost=c.ticc_switch_cost,
            ticc_max_iter=c.ticc_max_iter, ticc_admm=c.ticc_admm,
            n_tscf=c.n_tscf,
            dtw_max_iter=c.dtw_max_iter, dtw_max_fit=c.dtw_max_fit,
            dtw_radius=c.dtw_radius, dtw_impl=c.dtw_impl, rng=rng)
    except Exception as exc:  # TICC/k-means failures on degenerate data must not stop training
        return fail(f"TSCF extraction failed: {type(exc).__name__}: {exc}")
    record["timings"] = dict(tscfs.timings)
    x = tscfs.presence()
    first = tscfs.first_occurrence()
    rates = x.mean(0)
    record["tscfs"] = [
        {"name": tscf_name(i), "n_segments": int(sum(s.tscf == i for s in tscfs.segments)),
         "presence_rate": float(rates[i]),
         "mean_length": float(np.mean([s.stop - s.start for s in tscfs.segments if s.tscf == i])),
         "mean_first_position": float(np.nanmean(first[:, i])) if np.isfinite(first[:, i]).any() else None,
         "centroid": np.round(tscfs.centroids[i], 4).tolist()}
        for i in range(tscfs.n_tscf)]
    record["segments_per_episode"] = len(tscfs.segments) / len(episodes)
    floor = presence_floor(len(episodes), float(c.min_presence))
    counts = x.sum(0)
    informative = [i for i in range(tscfs.n_tscf) if floor <= counts[i] <= len(episodes) - floor]
    record["excluded_tscfs"] = [tscf_name(i) for i in range(tscfs.n_tscf) if i not in informative]
    record["aliased_tscfs"] = {}  # every record with TSCFs has the key, also one that falls back next
    if floor > 1:  # only then, so records of the default reading stay as they were
        record["min_presence_episodes"] = floor
    if not informative:
        if floor > 1:
            return fail(f"every TSCF is present in, or absent from, fewer than {floor} of {len(episodes)} "
                        "episodes (causal.min_presence)")
        return fail("every TSCF occurs in all episodes or in none: presence carries no information")
    kept, aliases = independent_columns(x, informative, returns)
    record["aliased_tscfs"] = {tscf_name(i): [tscf_name(j), sign] for i, (j, sign) in aliases.items()}
    names = [tscf_name(i) for i in kept]
    columns = {tscf_name(i): x[:, i] for i in kept}
    columns[OUTCOME] = returns

    def precedence(a: str, b: str) -> float:
        ia, ib = int(a[1:]) - 1, int(b[1:]) - 1
        both = np.isfinite(first[:, ia]) & np.isfinite(first[:, ib])
        if not both.any():
            return 0.5
        fa, fb = first[both, ia], first[both, ib]
        return float(np.mean(fa < fb) + 0.5 * np.mean(fa == fb))

    try:
        table = analyse_table(columns, OUTCOME, precedence, names + [OUTCOME], alpha=c.alpha,
                              penalty_discount=c.penalty_discount)
    except Exception as exc:  # singular covariances etc.
        return fail(f"causal discovery failed: {type(exc).__name__}: {exc}")
    record["timings"].update(table.timings)
    record.update(table.to_dict())
    tau = {tscf_name(i): 0.0 for i in range(tscfs.n_tscf)}
    tau.update({k: v for k, v in table.total.items() if k in tau})
    for i, (j, sign) in aliases.items():
        if sign:  # an exact copy (+1) or complement (-1) of a kept TSCF shares its effect
            tau[tscf_name(i)] = sign * tau[tscf_name(j)]
    if not all(np.isfinite(v) for v in tau.values()):
        return fail("non-finite causal strengths", tscf_strength=tau)
    record["tscf_strength"] = tau
    record["outcome_sd"] = float(returns.std())
    strengths = strengths_by_label(tau, tscfs.labels)
    record["timings"]["total_s"] = time.perf_counter() - t_start
    record["fallback"] = None
    return Analysis(strengths, record, tscfs, table, tau)


def presence_floor(n_episodes: int, min_presence: float) -> int:
    """Fewest episodes a TSCF must be present in, and absent from, to get a strength.

    1 (present somewhere, absent somewhere) for ``min_presence = 0``; otherwise
    max(10, ceil(min_presence * n_episodes)): an indicator seen in a handful of episodes
    can reach |z| up to 1 / sqrt(p (1 - p)) by chance alone (docs/causal.md, "Readings")."""
    if min_presence <= 0:
        return 1
    return max(10, math.ceil(min_presence * n_episodes - 1e-9))


def strengths_by_label(tau: dict[str, float], labels: list[np.ndarray]) -> list[np.ndarray]:
    """Per-step strengths of each episode: the strength of the TSCF each step belongs to."""
    per_tscf = np.array([tau[tscf_name(i)] for i in range(len(tau))])
    return [per_tscf[lab] for lab in labels]
