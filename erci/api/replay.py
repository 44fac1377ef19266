"""The public replay: one builder of storage + sampler + causal provider, and
:class:`CausalReplay`, ERCI/PERCI replay for a DDPG/TD3 training loop of one's own.

``erci.train`` and this module's :class:`CausalReplay` (and so the SB3 buffer in
``erci.integrations.sb3``) build their replay with :func:`build_replay`, from the config
objects (``BufferConfig``, ``CausalConfig``); a new ``buffer.*`` switch is a field and its
check in erci/config.py, its behaviour in erci/replay/samplers.py and one argument in
``erci.replay.make_sampler`` (docs/design.md, "Adding a buffer switch").

This module sits above replay/ (which knows nothing of causal/) and causal/ (which knows
nothing of RL): it is where the two meet.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from erci.causal.provider import CausalProvider
from erci.config import CAUSAL_BUFFERS, BufferConfig, CausalConfig, closest_key, validate_buffer, validate_causal
from erci.replay import Batch, ReplayBuffer, Sampler, StrengthProvider, TransitionStorage, make_sampler
from erci.replay.samplers import ERCISampler, PERCISampler

# storage -> the strengths provider of a run (erci.train's tests give their own)
ProviderFactory = Callable[[TransitionStorage], StrengthProvider]
# BufferConfig fields CausalReplay sets from an argument of its own, and that argument
_SET_BY_REPLAY = {"name": "variant", "analyse_warmup": "temp_start"}


@dataclass(frozen=True)
class Replay:
    """What :func:`build_replay` returns: the pieces a training loop holds."""

    storage: TransitionStorage
    sampler: Sampler
    buffer: ReplayBuffer  # storage + sampler: add, draw, batch, update_priorities
    provider: StrengthProvider | None  # the causal module (None: uniform, PER, the warm-up control)


def build_replay(buffer: BufferConfig, causal: CausalConfig, obs_dim: int, act_dim: int, *,
                 learning_starts: int = 0, seed: int = 0, records_path: str | Path | None = None,
                 device: str | torch.device = "cpu", provider_factory: ProviderFactory | None = None) -> Replay:
    """Build the replay a buffer config describes: ring storage, its sampler and, for ERCI
    and PERCI, the causal provider (records appended to ``records_path``).

    The one builder of ``erci.train`` and :class:`CausalReplay`; the configs are validated
    here, by the same checks as the CLI's. ``learning_starts`` is the random warm-up
    (``env.learning_starts``): what ``analyse_warmup=false`` keeps out of the analyses and
    what the warm-up control weights. ``provider_factory`` replaces the causal module
    (tests; a provider of one's own)."""
    validate_buffer(buffer, learning_starts)
    validate_causal(causal)
    storage = TransitionStorage(buffer.capacity, obs_dim, act_dim)
    provider: StrengthProvider | None = None
    if buffer.name in CAUSAL_BUFFERS and buffer.strengths != "warmup":
        if provider_factory is not None:
            provider = provider_factory(storage)
        else:
            provider = CausalProvider(causal, storage, None if records_path is None else Path(records_path), seed,
                                      strength_scale=buffer.strength_scale, strengths=buffer.strengths)
    sampler = make_sampler(buffer, provider, learning_starts=learning_starts)
    return Replay(storage, sampler, ReplayBuffer(storage, sampler, torch.device(device)), provider)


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


def too_few_episodes(temp_capacity: int, min_episodes: int, episode_length: int) -> str | None:
    """Why every causal analysis would fall back when each episode has ``episode_length``
    steps (the temporary buffer holds fewer than ``causal.min_episodes``), or None."""
    per_refresh = temp_capacity / episode_length
    if per_refresh >= min_episodes:
        return None
    return (f"temp_capacity {temp_capacity} holds about {per_refresh:.1f} episodes of {episode_length} steps, "
            f"fewer than causal.min_episodes ({min_episodes}): every causal analysis would fall back")


def never_fills(temp_capacity: int, max_episodes: int, episode_length: int, temp_start: int = 0) -> str | None:
    """Why no causal analysis can run in ``max_episodes`` episodes of at most
    ``episode_length`` steps, the first ``temp_start`` transitions kept out (the temporary
    buffer never fills), or None: the one warning of ``erci.train`` and :class:`CausalReplay`."""
    most = max_episodes * episode_length - temp_start
    if most >= temp_capacity:
        return None
    skipped = f", less the {temp_start} warm-up transitions kept out" if temp_start else ""
    return (f"temp_capacity {temp_capacity} can never fill: the run collects at most {max(most, 0)} transitions "
            f"({max_episodes} episodes of at most {episode_length} steps{skipped}), so no causal analysis will "
            "run and the replay stays uniform")


def _check_buffer_keys(keys: dict[str, Any]) -> None:
    """Refuse a keyword that is no ``buffer.*`` key CausalReplay passes on, naming the closest
    (``erci.config.closest_key``, the CLI's suggestion)."""
    # temp_capacity is an argument of its own, so it never arrives here
    allowed = [f.name for f in fields(BufferConfig) if f.name not in (*_SET_BY_REPLAY, "temp_capacity")]
    for key in keys:
        if key in _SET_BY_REPLAY:
            raise TypeError(f"CausalReplay: {key!r} is set by its own argument {_SET_BY_REPLAY[key]!r}")
        if key not in allowed:
            close = (closest_key(f"buffer.{key}") or "").removeprefix("buffer.")
            raise TypeError(f"CausalReplay: unexpected keyword {key!r}"
                            + (f"; did you mean {close!r}?" if close in allowed else "")
                            + f" (the buffer keys: {', '.join(allowed)})")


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

    The other keywords (``**buffer``) are the ``buffer.*`` keys of ``python -m erci.train``,
    with the same defaults (erci/config.py ``BufferConfig``; docs/design.md, "Replay"),
    built by the same builder (:func:`build_replay`) and checked by the same validation:
    ``capacity``, ``eta``, ``temperature``, ``importance_sampling``,
    ``signed_strength``, ``strength_scale``, ``strengths`` (causal | shuffled | zero),
    PER's ``alpha``, ``beta_start``, ``beta_end``, ``priority_eps``, and the readings of
    the paper's open steps (docs/causal.md, "Readings"): ``weight_scope``, ``stratified``,
    ``perci_mix`` and ``temp_start`` (transitions kept out of the analyses, e.g. a random
    warm-up: ``buffer.analyse_warmup=false`` with ``env.learning_starts``). ``causal`` holds
    the analysis' knobs. Analyses' records are kept in :attr:`analyses` and, with
    ``records_path``, appended to that JSON-lines file."""

    def __init__(self, obs_dim: int, act_dim: int, max_episodes: int, *, variant: str = "erci",
                 episode_length: int | None = None, temp_capacity: int | None = None, refreshes: int = 4,
                 temp_start: int = 0, causal: CausalConfig | None = None, seed: int = 0,
                 records_path: str | Path | None = None, device: str | torch.device = "cpu",
                 **buffer: Any) -> None:
        causal = CausalConfig() if causal is None else causal
        if not isinstance(causal, CausalConfig):
            raise TypeError(f"causal: must be an erci.config.CausalConfig, got {type(causal).__name__} "
                            "(for a dict of knobs: CausalConfig(**knobs))")
        if variant not in CAUSAL_BUFFERS:
            raise ValueError(f"variant: must be one of {CAUSAL_BUFFERS}, got {variant!r} "
                             "(uniform replay and PER: erci.replay.make_sampler)")
        _check_buffer_keys(buffer)
        for key, value, least in (("obs_dim", obs_dim, 1), ("act_dim", act_dim, 1),
                                  ("max_episodes", max_episodes, 1), ("temp_start", temp_start, 0),
                                  ("seed", seed, 0)):
            if value < least:
                raise ValueError(f"{key}: must be >= {least}, got {value}")
        if episode_length is not None and episode_length < 1:
            raise ValueError(f"episode_length: must be >= 1, got {episode_length}")
        if buffer.get("strengths") == "warmup":
            raise ValueError("strengths='warmup' is a control of the training CLI's protocol (python -m "
                             "erci.train buffer.strengths=warmup), not a replay for a loop of one's own")
        capacity = int(buffer.get("capacity", BufferConfig.capacity))
        if temp_capacity is None:
            if episode_length is None:
                raise ValueError("temp_capacity: give it (transitions per causal analysis; the paper's is "
                                 "100,000) or give episode_length so that it can be derived")
            temp_capacity = min(refresh_capacity(max_episodes, episode_length, refreshes, causal.min_episodes,
                                                 temp_start), capacity)
        # temp_start is the run's random warm-up as the CLI's buffer.analyse_warmup=false reads it
        buffer_cfg = BufferConfig(name=variant, temp_capacity=temp_capacity, analyse_warmup=temp_start == 0,
                                  **buffer)
        self.config, self.causal_config = buffer_cfg, causal
        self.max_episodes, self.episode_length = int(max_episodes), episode_length
        self.temp_capacity, self.temp_start = int(temp_capacity), int(temp_start)
        replay = build_replay(buffer_cfg, causal, obs_dim, act_dim, learning_starts=temp_start, seed=seed,
                              records_path=records_path, device=device)
        assert isinstance(replay.provider, CausalProvider)
        assert isinstance(replay.sampler, ERCISampler | PERCISampler)
        self.storage, self.sampler, self.buffer, self.provider = (replay.storage, replay.sampler, replay.buffer,
                                                                  replay.provider)
        self.analyses: list[dict[str, Any]] = []
        self.provider.on_record = self.analyses.append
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
        for message in (too_few_episodes(self.temp_capacity, self.causal_config.min_episodes, self.episode_length),
                        never_fills(self.temp_capacity, self.max_episodes, self.episode_length, self.temp_start)):
            if message is not None:
                warnings.warn(message, stacklevel=3)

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
