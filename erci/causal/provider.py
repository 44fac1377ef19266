"""The causal module as ERCI/PERCI's strength provider, with one JSON record per refresh,
and :class:`CausalReplay`, ERCI/PERCI replay for a training loop of one's own
(docs/library.md).

Records go to ``<run_dir>/causal_records.jsonl`` (one line per analysis, fallbacks
included), flushed and fsynced as they are written, so ``erci.explain`` can draw any
run after the fact.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import math
import os
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from erci.causal.pipeline import analyse_episodes, group_episodes, strengths_by_label
from erci.config import (
    STRENGTH_SCALES,
    STRENGTH_SOURCES,
    AlgoConfig,
    BufferConfig,
    CausalConfig,
    ProfileConfig,
    RunConfig,
    validate,
)
from erci.replay import Batch, ReplayBuffer, make_sampler
from erci.replay.samplers import ERCISampler, PERCISampler
from erci.replay.storage import TransitionStorage
from erci.run.layout import CAUSAL_RECORDS

log = logging.getLogger(__name__)


@contextlib.contextmanager
def keep_torch_threads() -> Iterator[None]:
    """Restore torch's intra-op thread count after the block if something in it changed it.

    The first TICC call of a training process left torch's OpenMP pool at every core
    (observed with torch 2.13, numba's OpenMP threading layer and scikit-learn's and the
    system's libgomp loaded beside torch's; it depends on import order), so a run with
    ``torch_threads=1`` silently ran its updates on two threads after its first refresh,
    competing with the other sweep worker. Logged once per process when it happens."""
    threads = torch.get_num_threads()
    try:
        yield
    finally:
        now = torch.get_num_threads()
        if now != threads:
            torch.set_num_threads(threads)
            _log_threads_reset(threads, now)


@functools.cache  # once per process and pair of counts
def _log_threads_reset(threads: int, changed_to: int) -> None:
    log.info("the causal analysis changed torch's thread count from %d to %d; restored to %d",
             threads, changed_to, threads)


def derangement(n: int, rng: np.random.Generator) -> np.ndarray:
    """A uniformly random permutation of range(n) with no fixed point (n >= 2): the
    placebo moves every TSCF's strength to another TSCF."""
    if n < 2:
        raise ValueError(f"a derangement needs at least 2 elements, got {n}")
    while True:  # about e tries on average
        p = rng.permutation(n)
        if not np.any(p == np.arange(n)):
            return p


def weight_strengths(tau: dict[str, float], outcome_sd: float, scale: str, source: str,
                     rng: np.random.Generator) -> tuple[dict[str, float], dict[str, str] | None]:
    """The per-TSCF strengths that become replay weights, and the placebo's mapping.

    ``scale="outcome_sd"`` divides tau (return units) by the refresh's standard deviation
    of the return: the weights then do not change when every return is multiplied by a
    constant, and strengths from refreshes with wide and narrow return spreads are on one
    scale (DESIGN §3). ``source="shuffled"`` (the placebo) gives TSCF i the strength of
    TSCF p(i) for a random derangement p; ``source="zero"`` (the flat control) gives every
    TSCF 0, so the weights stay equal."""
    names = sorted(tau, key=lambda k: int(k[1:]))
    div = outcome_sd if scale == "outcome_sd" else 1.0
    z = {k: tau[k] / div for k in names}
    if source == "zero":
        return {k: 0.0 for k in names}, None
    if source != "shuffled":
        return z, None
    perm = derangement(len(names), rng)
    mapping = {names[i]: names[int(perm[i])] for i in range(len(names))}
    return {k: z[mapping[k]] for k in names}, mapping


class CausalProvider:
    """Callable: storage slots -> causal replay strengths (or None when the analysis fell back).

    ERCI's and PERCI's samplers call it when their temporary buffer is full. ``config`` is
    the analysis' :class:`~erci.config.CausalConfig`; ``strength_scale`` and ``strengths``
    are ``buffer.strength_scale`` (outcome_sd: z = tau / sd of the refresh's returns) and
    ``buffer.strengths`` (causal, or a control: shuffled, zero). Each analysis' record is
    appended to ``records_path`` (JSON lines) when one is given and kept as
    ``last_record``."""

    def __init__(self, config: CausalConfig, storage: TransitionStorage, records_path: Path | None = None,
                 seed: int = 0, strength_scale: str = "outcome_sd", strengths: str = "causal") -> None:
        if not isinstance(config, CausalConfig):
            # a dict used to be the interface; say how to pass it rather than fail later
            raise TypeError(f"CausalProvider takes an erci.config.CausalConfig, got {type(config).__name__} "
                            "(for a dict of knobs: CausalConfig(**knobs))")
        if strength_scale not in STRENGTH_SCALES:
            raise ValueError(f"invalid config key 'buffer.strength_scale': must be one of {STRENGTH_SCALES}, "
                             f"got {strength_scale!r}")
        if strengths not in STRENGTH_SOURCES:
            raise ValueError(f"invalid config key 'buffer.strengths': must be one of {STRENGTH_SOURCES}, "
                             f"got {strengths!r}")
        if strengths == "warmup":
            raise ValueError("buffer.strengths=warmup is the sampler's fixed-weight control: it takes no "
                             "causal provider (make_sampler(..., warmup_weights=n) builds it)")
        self.config = config
        self.storage = storage
        self.records_path = Path(records_path) if records_path is not None else None
        self.seed = seed
        self.strength_scale = strength_scale
        self.strengths = strengths
        self.n_calls = 0
        self.last_record: dict[str, Any] | None = None
        # an analysis whose strengths became weights waits for record_dose (the sampler's
        # dose after the refresh) before its record is written
        self._pending: dict[str, Any] | None = None
        # called with every analysis' record as it is made (the dose is added to it in place)
        self.on_record: Callable[[dict[str, Any]], None] | None = None

    def resume(self, n_calls: int) -> None:
        """Continue after ``n_calls`` analyses: drop records a killed run wrote after its
        last checkpoint (the resumed run writes them again, identically)."""
        self.n_calls = n_calls
        if self.records_path is not None and self.records_path.exists():
            lines = self.records_path.read_text().splitlines(keepends=True)
            self.records_path.write_text("".join(lines[:n_calls]))

    def record_dose(self, dose: dict[str, float]) -> None:
        """Complete the last analysis' record with the dose its weights give (the sampler's
        ``causal_tv`` and ``redirected_share`` right after the refresh) and write it."""
        if self._pending is None:
            raise RuntimeError("record_dose: no refresh is waiting for its dose")
        record, self._pending = self._pending, None
        record.update({f"{k}_after_refresh": float(v) for k, v in dose.items()})
        self._write(record)

    def flush(self) -> None:
        """Write a record still waiting for its dose (a sampler that reports none)."""
        if self._pending is not None:
            record, self._pending = self._pending, None
            self._write(record)

    def __call__(self, indices: np.ndarray) -> np.ndarray | None:
        self.flush()
        view = self.storage.view(indices)
        episodes = group_episodes(view.indices, view.episode, view.step, view.actions, view.rewards)
        rng = np.random.default_rng([self.seed, self.n_calls])
        t0 = time.perf_counter()
        with keep_torch_threads():
            analysis = analyse_episodes(episodes, self.config, rng)
        record = {"refresh": self.n_calls, "episode_ids": [int(view.episode.min()), int(view.episode.max())],
                  "wall_s": round(time.perf_counter() - t0, 4), **analysis.record}
        by_episode = None
        if analysis.ok:
            assert analysis.tscfs is not None
            # its own stream, so the placebo's analysis draws exactly what ERCI's would
            z, mapping = weight_strengths(analysis.tscf_strength, analysis.record["outcome_sd"],
                                          self.strength_scale, self.strengths,
                                          np.random.default_rng([self.seed, self.n_calls, 1]))
            record.update({"strength_scale": self.strength_scale, "strength_source": self.strengths,
                           "weight_strength": z, "placebo_mapping": mapping})
            by_episode = strengths_by_label(z, analysis.tscfs.labels)
        self.n_calls += 1
        self.last_record = record
        if self.on_record is not None:
            self.on_record(record)
        if by_episode is None:
            self._write(record)
            return None
        self._pending = record
        slots = np.concatenate([e.slots for e in episodes])
        values = np.concatenate(by_episode)
        out = np.empty(len(indices), dtype=np.float64)
        order = np.argsort(slots)
        out[:] = values[order[np.searchsorted(slots[order], indices)]]
        return out

    def _write(self, record: dict[str, Any]) -> None:
        if self.records_path is None:
            return
        with open(self.records_path, "a") as f:
            f.write(json.dumps(record, default=_json_default) + "\n")
            f.flush()
            os.fsync(f.fileno())


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def make_provider(cfg: RunConfig, storage: TransitionStorage, run_dir: Path) -> CausalProvider:
    """The provider of a training run (erci/train.py): the run's causal and buffer keys,
    records in ``<run_dir>/causal_records.jsonl``."""
    return CausalProvider(cfg.causal, storage, Path(run_dir) / CAUSAL_RECORDS, cfg.seed,
                          strength_scale=cfg.buffer.strength_scale, strengths=cfg.buffer.strengths)


def refresh_capacity(max_episodes: int, episode_length: int, refreshes: int = 4,
                     min_episodes: int = CausalConfig.min_episodes, temp_start: int = 0) -> int:
    """A temporary-buffer size that gives a run of ``max_episodes`` episodes of about
    ``episode_length`` steps ``refreshes`` causal analyses, each over at least
    ``min_episodes`` episodes (``causal.min_episodes``: fewer and the analysis falls back).

    The first ``temp_start`` transitions never enter the buffer, so they do not count. When
    the run is too short for ``refreshes`` analyses of ``min_episodes`` episodes it gets
    fewer, never smaller ones. ``make demo`` (60 Pendulum episodes of 200 steps, 4
    refreshes) gives 3000; the paper's value is 100,000 transitions."""
    for key, value, least in (("max_episodes", max_episodes, 1), ("episode_length", episode_length, 1),
                              ("refreshes", refreshes, 1), ("min_episodes", min_episodes, 1),
                              ("temp_start", temp_start, 0)):
        if value < least:
            raise ValueError(f"{key}: must be >= {least}, got {value}")
    analysable = max_episodes - math.ceil(temp_start / episode_length)
    return max(min_episodes, analysable // refreshes) * episode_length


class CausalReplay:
    """ERCI or PERCI experience replay for a DDPG/TD3 training loop of your own.

    One object holds the transition storage, the sampler (paper Eq. 6) and the causal
    module that reweights transitions whenever ``temp_capacity`` new ones have been added
    (docs/library.md). Per environment step call :meth:`add`; per gradient step
    :meth:`sample`, weight the TD loss by ``batch.weights`` and hand the |TD errors| back
    to :meth:`update_priorities` (PERCI's TD priorities; ERCI ignores them).

    ``max_episodes`` is the run's length E_max in the curriculum
    mu = eta * sqrt(E_max^2 - E^2) / E_max: mu follows the episode numbers of :meth:`add`
    (counted from its ``terminated``/``truncated`` flags unless ``episode=`` is given), so
    it cannot silently stay at eta. ``temp_capacity`` is the number of transitions per
    causal analysis; left out, it is derived from ``episode_length`` by
    :func:`refresh_capacity` (``refreshes`` analyses, each over at least
    ``causal.min_episodes`` episodes). The paper's 100,000 needs a run of over 100,000
    steps before the first analysis.

    The other keywords are the ``buffer.*`` keys of ``python -m erci.train``, with the same
    defaults (erci/config.py ``BufferConfig``; docs/design.md, "Replay"), and are checked
    as it checks them: ``eta``, ``temperature``, ``importance_sampling``,
    ``signed_strength``, ``strength_scale``, ``strengths`` (causal | shuffled | zero),
    PER's ``alpha``, ``beta_start``, ``beta_end``, ``priority_eps``, and the readings of
    the paper's open steps (docs/causal.md, "Readings"): ``weight_scope``, ``stratified``,
    ``perci_mix`` and ``temp_start`` (transitions kept out of the analyses, e.g. a random
    warm-up: ``buffer.analyse_warmup=false`` with ``env.learning_starts``). ``causal`` holds
    the analysis' knobs. Analyses' records are kept in :attr:`analyses` and, with
    ``records_path``, appended to that JSON-lines file."""

    def __init__(self, obs_dim: int, act_dim: int, max_episodes: int, *, variant: str = "erci",
                 episode_length: int | None = None, temp_capacity: int | None = None, refreshes: int = 4,
                 capacity: int = BufferConfig.capacity, eta: float = BufferConfig.eta,
                 temperature: float = BufferConfig.temperature,
                 importance_sampling: bool = BufferConfig.importance_sampling,
                 signed_strength: bool = BufferConfig.signed_strength,
                 strength_scale: str = BufferConfig.strength_scale, strengths: str = BufferConfig.strengths,
                 weight_scope: str = BufferConfig.weight_scope, temp_start: int = 0,
                 stratified: bool = BufferConfig.stratified, perci_mix: str = BufferConfig.perci_mix,
                 alpha: float = BufferConfig.alpha, beta_start: float = BufferConfig.beta_start,
                 beta_end: float = BufferConfig.beta_end, priority_eps: float = BufferConfig.priority_eps,
                 causal: CausalConfig | None = None, seed: int = 0, records_path: str | Path | None = None,
                 device: str | torch.device = "cpu") -> None:
        causal = CausalConfig() if causal is None else causal
        if not isinstance(causal, CausalConfig):
            raise TypeError(f"causal: must be an erci.config.CausalConfig, got {type(causal).__name__} "
                            "(for a dict of knobs: CausalConfig(**knobs))")
        if variant not in ("erci", "perci"):
            raise ValueError(f"variant: must be 'erci' or 'perci', got {variant!r} "
                             "(uniform replay and PER: erci.replay.make_sampler)")
        for key, value, least in (("obs_dim", obs_dim, 1), ("act_dim", act_dim, 1),
                                  ("max_episodes", max_episodes, 1), ("temp_start", temp_start, 0),
                                  ("seed", seed, 0)):
            if value < least:
                raise ValueError(f"{key}: must be >= {least}, got {value}")
        if episode_length is not None and episode_length < 1:
            raise ValueError(f"episode_length: must be >= 1, got {episode_length}")
        if temp_capacity is None:
            if episode_length is None:
                raise ValueError("temp_capacity: give it (transitions per causal analysis; the paper's is "
                                 "100,000) or give episode_length so that it can be derived")
            temp_capacity = min(refresh_capacity(max_episodes, episode_length, refreshes, causal.min_episodes,
                                                 temp_start), capacity)
        buffer_cfg = BufferConfig(
            name=variant, capacity=capacity, alpha=alpha, beta_start=beta_start, beta_end=beta_end,
            priority_eps=priority_eps, eta=eta, temperature=temperature, temp_capacity=temp_capacity,
            importance_sampling=importance_sampling, signed_strength=signed_strength,
            strength_scale=strength_scale, strengths=strengths, weight_scope=weight_scope,
            stratified=stratified, perci_mix=perci_mix)
        # The training CLI's checks, so both refuse the same values with the same key names; the
        # algorithm's batch size is not the replay's business here (batch 1 passes any capacity).
        validate(RunConfig(algo=AlgoConfig(batch_size=1), buffer=buffer_cfg, causal=causal,
                           profile=ProfileConfig(episodes=max_episodes), seed=seed))
        self.config, self.causal_config = buffer_cfg, causal
        self.max_episodes, self.episode_length = int(max_episodes), episode_length
        self.temp_capacity, self.temp_start = int(temp_capacity), int(temp_start)
        self.storage = TransitionStorage(capacity, obs_dim, act_dim)
        self.provider = CausalProvider(causal, self.storage, None if records_path is None else Path(records_path),
                                       seed, strength_scale=strength_scale, strengths=strengths)
        self.analyses: list[dict[str, Any]] = []
        self.provider.on_record = self.analyses.append
        sampler = make_sampler(variant, capacity, alpha=alpha, beta_start=beta_start, beta_end=beta_end,
                               priority_eps=priority_eps, eta=eta, temperature=temperature,
                               temp_capacity=temp_capacity, importance_sampling=importance_sampling,
                               signed_strength=signed_strength, provider=self.provider,
                               weight_scope=weight_scope, temp_start=temp_start, stratified=stratified,
                               perci_mix=perci_mix)
        assert isinstance(sampler, ERCISampler | PERCISampler)
        self.sampler = sampler
        self.buffer = ReplayBuffer(self.storage, sampler, torch.device(device))
        self.rng = np.random.default_rng(seed)
        self._episode = 0  # the episode the next add belongs to (unless add is told another)
        self._last: tuple[int, int] | None = None  # (episode, step) of the last add
        self._progress_at: int | None = None  # the episode mu and beta were last set for
        self._warned: set[str] = set()
        self._samples = 0
        self._priority_updates = 0
        if episode_length is not None:
            self._check_run_length()
        self.set_progress(0)

    def _check_run_length(self) -> None:
        """Warn when the expected run gets no analysis, or analyses that must fall back."""
        assert self.episode_length is not None
        per_refresh = self.temp_capacity / self.episode_length
        if per_refresh < self.causal_config.min_episodes:
            warnings.warn(f"temp_capacity {self.temp_capacity} holds about {per_refresh:.1f} episodes of "
                          f"{self.episode_length} steps, fewer than causal.min_episodes "
                          f"({self.causal_config.min_episodes}): every causal analysis would fall back",
                          stacklevel=3)
        steps = self.max_episodes * self.episode_length - self.temp_start
        if steps < self.temp_capacity:
            warnings.warn(f"temp_capacity {self.temp_capacity} is more than the {max(steps, 0)} transitions "
                          f"{self.max_episodes} episodes of {self.episode_length} steps add after temp_start: "
                          "no causal analysis will run and the replay stays uniform", stacklevel=3)

    def _warn_once(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            warnings.warn(message, stacklevel=3)

    def __len__(self) -> int:
        return self.storage.size

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
            terminated: bool, truncated: bool, *, episode: int | None = None, step: int | None = None) -> int:
        """Store one transition and return its slot; the causal analysis runs in this call
        when it fills the temporary buffer.

        ``terminated`` cuts the bootstrap (the TD target); ``terminated or truncated`` ends
        the episode. The causal module rebuilds episodes from their numbers and step
        indices: by default they are counted here (episode 0, 1, ... from those flags, step
        0, 1, ... inside one); pass ``episode=`` (and ``step=``) to number them yourself.
        A new episode number sets mu and beta for that episode (:meth:`set_progress`)."""
        ep = self._episode if episode is None else int(episode)
        if self._last is not None and ep < self._last[0]:
            raise ValueError(f"episode: episode numbers must not decrease (got {ep} after {self._last[0]}); "
                             "the causal module groups transitions into episodes by them")
        if ep != self._progress_at:
            self.set_progress(ep)
        if step is not None:
            st = int(step)
        else:
            st = self._last[1] + 1 if self._last is not None and ep == self._last[0] else 0
        index = self.buffer.add(obs, action, float(reward), next_obs, bool(terminated), ep, st)
        self._last = (ep, st)
        self._episode = ep + 1 if (terminated or truncated) else ep
        if (terminated or truncated) and ep == self.max_episodes - 1:
            self._check_analyses()
        return index

    def _check_analyses(self) -> None:
        """At the end of the run's last episode: warn if no causal weight was ever used."""
        if self.n_analyses == 0:
            self._warn_once("no_analysis", f"the run's last episode ended and no causal analysis ran: "
                            f"temp_capacity ({self.temp_capacity}) is more than the transitions it added "
                            f"after temp_start ({self.temp_start}), so the replay was uniform throughout")
        elif self.n_refreshes == 0:
            reasons = sorted({str(a.get("fallback")) for a in self.analyses})
            self._warn_once("all_fell_back", f"every causal analysis of the run fell back ({'; '.join(reasons)}), "
                            "so the replay was uniform throughout")

    def sample(self, batch_size: int, rng: np.random.Generator | None = None) -> Batch:
        """A batch of ``batch_size`` transitions (drawn with replacement) as tensors on the
        replay's device: ``obs, actions, rewards, next_obs, terminated`` and ``weights``, the
        importance weights to multiply the per-transition TD loss by (ones for ERCI unless
        ``importance_sampling``), plus ``indices``, the slots to give ``update_priorities``.
        ``rng`` defaults to the replay's own generator (seeded by ``seed``)."""
        return self.buffer.batch(*self.draw(batch_size, rng))

    def draw(self, batch_size: int, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The slots and importance weights of a batch without building tensors, for a loop
        that reads the transitions itself (``storage.obs[slots]``, ``storage.next_obs(slots)``,
        ...): what :meth:`sample` draws."""
        if batch_size < 1:
            raise ValueError(f"batch_size: must be >= 1, got {batch_size}")
        if len(self) == 0:
            raise ValueError("sample: the replay is empty; add transitions first (TD3 usually starts "
                             "learning after a warm-up of random actions)")
        self._samples += 1
        if self.config.name == "perci" and self._priority_updates == 0 and self._samples > 100:
            self._warn_once("priorities", "PERCI has drawn 100 batches without update_priorities: its TD "
                            "priorities all stay at the initial maximum, so its TD part is uniform")
        return self.buffer.draw(batch_size, self.rng if rng is None else rng)

    def update_priorities(self, indices: np.ndarray, td_abs: np.ndarray | torch.Tensor) -> None:
        """Give the batch's |TD errors| (one per index, e.g. TD3's larger of the twin
        critics') back: PERCI's TD priorities; ERCI ignores them."""
        if isinstance(td_abs, torch.Tensor):
            td_abs = td_abs.detach().cpu().numpy()
        td = np.asarray(td_abs, dtype=np.float64).reshape(-1)
        if td.shape != np.shape(indices):
            raise ValueError(f"td_abs: {td.shape[0]} values for {len(indices)} indices")
        self._priority_updates += 1
        self.buffer.update_priorities(indices, td)

    def set_progress(self, episode: int) -> None:
        """Set mu (paper Eq. 6) and the IS exponent beta for ``episode`` of ``max_episodes``.

        :meth:`add` calls it at each new episode number; call it yourself only to move them
        earlier, e.g. when a loop samples before the first add of an episode."""
        if episode < 0:
            raise ValueError(f"episode: must be >= 0, got {episode}")
        if episode >= self.max_episodes:
            self._warn_once("past_end", f"episode {episode} is past max_episodes ({self.max_episodes}): mu stays 0, "
                            "the causal weights are no longer used")
        self.sampler.set_progress(episode, self.max_episodes)
        self._progress_at = episode

    @property
    def mu(self) -> float:
        """The share of each batch drawn from the causal weights now (paper Eq. 6)."""
        return self.sampler.mu

    @property
    def beta(self) -> float:
        """The importance-sampling exponent now (PERCI, and ERCI with importance_sampling)."""
        return self.sampler.beta

    @property
    def n_analyses(self) -> int:
        """Causal analyses run so far, fallbacks included."""
        return self.sampler.n_analyses

    @property
    def n_refreshes(self) -> int:
        """Analyses whose strengths became replay weights."""
        return self.sampler.causal.n_refreshes

    @property
    def n_fallbacks(self) -> int:
        """Analyses that fell back (the transitions kept the mean weight; the record says why)."""
        return self.sampler.failed_refreshes

    def probabilities(self) -> np.ndarray:
        """p_i, the probability that one batch element is slot i, for every stored slot
        (length ``len(self)``, sums to 1): (1 - mu) q_i + mu w_i, q uniform for ERCI and PER's
        normalised priorities for PERCI (paper Eq. 6)."""
        if len(self) == 0:
            return np.zeros(0)
        return self.sampler.sampling_probs(len(self))

    def causal_weights(self) -> np.ndarray:
        """w_i, the causal replay weights over the stored slots (length ``len(self)``, sum
        1): softmax of the strengths of the analysed slots, the mean weight for the rest."""
        if len(self) == 0:
            return np.zeros(0)
        return self.sampler.causal_probs(len(self))

    def stats(self) -> dict[str, float]:
        """The sampler's statistics, as in episodes.csv: mu, causal_ess (effective sample
        size of the causal weights / pool), causal_refreshes, failed_refreshes, ..."""
        return self.sampler.stats(self.storage.size)

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: storage, sampler, counters, the generator."""
        return {"replay": self.buffer.state_dict(), "episode": self._episode, "last": self._last,
                "progress_at": self._progress_at, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`state_dict`; records written after it to ``records_path`` are
        dropped (they are written again). :attr:`analyses` keeps only this process's."""
        self.buffer.load_state_dict(state["replay"])
        self._episode, self._progress_at = int(state["episode"]), state["progress_at"]
        self._last = None if state["last"] is None else (int(state["last"][0]), int(state["last"][1]))
        self.rng.bit_generator.state = state["rng"]
        # the analyses' random streams are keyed on their count, so continue it (as train.py does)
        self.provider.resume(self.sampler.n_analyses)
