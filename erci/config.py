"""Structured configuration: the schema every Hydra config is checked against.

Hydra composes YAML groups from ``conf/``; :func:`load_config` merges the result onto
these dataclasses (so an unknown key or a value of the wrong type fails with the key's
name) and :func:`validate` checks ranges and cross-field constraints before any
environment or network is built.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from dataclasses import dataclass, field, fields
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException


class ConfigError(ValueError):
    """An invalid configuration value; the message names the offending key."""


@dataclass
class AlgoConfig:
    """DDPG and TD3 share this schema: DDPG is TD3 with one critic, no target smoothing
    and policy delay 1."""

    name: str = "td3"
    hidden_sizes: list[int] = field(default_factory=lambda: [256, 256])
    actor_lr: float = 3e-4
    critic_lr: float = 3e-4
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    exploration_noise: float = 0.1
    n_critics: int = 2
    policy_delay: int = 2
    target_noise: float = 0.2
    target_noise_clip: float = 0.5
    gradient_steps: int = 1
    td_priority: str = "max"
    batched_critics: bool = True
    fused_adam: bool = True
    # true: both steps form their gradients with the hand-derived backward of the stacked
    # critics and the actor (erci/agents/networks.py: the operations autograd would run, in
    # its order, the same bits); false: through autograd, the readable reference. Needs
    # batched_critics. It changes no result, so it is recorded in provenance, not compared.
    manual_backward: bool = True


@dataclass
class BufferConfig:
    """Replay pool and sampler. Fields unused by a sampler are ignored by it."""

    name: str = "uniform"
    capacity: int = 1_000_000
    # PER (Schaul et al. 2016)
    alpha: float = 0.6
    beta_start: float = 0.4
    beta_end: float = 1.0
    priority_eps: float = 1e-6
    # ERCI / PERCI (paper Eq. 6 and the temporary buffer)
    eta: float = 0.5
    temperature: float = 1.0
    temp_capacity: int = 100_000
    importance_sampling: bool = False
    signed_strength: bool = False
    # How causal strengths become replay weights (DESIGN §3): outcome_sd divides tau by the
    # refresh's standard deviation of the return (scale-free); none keeps tau in return units.
    strength_scale: str = "outcome_sd"
    # causal: the analysis' strengths; shuffled: the placebo control, the same strengths
    # deranged across TSCFs (same weight distribution, causal information destroyed);
    # zero: the flat control, every strength 0 (the same analyses, equal weights: ERCI's
    # sampler, curriculum and stratified draws without any reweighting); warmup: the
    # known-harm positive control, the causal half uniform over the env.learning_starts
    # random warm-up transitions only, no analysis (docs/results-dose.md; never a reading).
    strengths: str = "causal"
    # Readings of the paper's open steps (docs/causal.md, "Readings"); the defaults are the
    # reading of every committed run. weight_scope: slots (one softmax over every analysed
    # slot) | refresh (one softmax per refresh, among its own slots). analyse_warmup: false
    # keeps the random warm-up (env.learning_starts) out of the temporary buffer.
    # stratified: false draws ERCI's causal share i.i.d. instead of one per tree slice.
    # perci_mix: share (the causal part has the share mu) | dilute (normalised causal
    # weights added to the TD priorities in one tree).
    weight_scope: str = "slots"
    analyse_warmup: bool = True
    stratified: bool = True
    perci_mix: str = "share"


@dataclass
class EnvConfig:
    """One environment of the study; ``kwargs`` go to ``gymnasium.make`` and
    ``highway_config`` to highway-env's ``configure`` (full top-level keys)."""

    name: str = "pendulum"
    id: str = "Pendulum-v1"
    family: str = "gym"
    learning_starts: int = 1000
    max_episode_steps: int | None = None
    fast: bool = False
    fast_id: str | None = None
    async_step: bool = False
    kwargs: dict[str, Any] = field(default_factory=dict)
    highway_config: dict[str, Any] = field(default_factory=dict)


@dataclass
class ProfileConfig:
    """Budget of a run: how many episodes, how often to checkpoint."""

    name: str = "quick"
    episodes: int = 100
    seeds: list[int] = field(default_factory=lambda: [0])
    checkpoint_every: int = 10


@dataclass
class CausalConfig:
    """The causal module (DESIGN §4): TICC, DTW k-means, GFCI and strength knobs."""

    ticc_window: int = 1
    ticc_clusters: int = 4
    ticc_sparsity: float = 0.11
    ticc_switch_cost: float = 2.0
    ticc_max_iter: int = 100
    ticc_admm: str = "vectorised"
    n_tscf: int = 6
    dtw_max_iter: int = 10
    dtw_max_fit: int = 200
    dtw_radius: int | None = None
    dtw_impl: str = "numba"
    alpha: float = 0.05
    penalty_discount: float = 1.0
    min_episodes: int = 10
    # 0: only TSCFs present in every episode or in none are excluded; a fraction f: a TSCF
    # present in, or absent from, fewer than max(10, ceil(f * episodes)) episodes gets no
    # strength (its |z| would rest on a handful of episodes).
    min_presence: float = 0.0


@dataclass
class LoggingConfig:
    progress_bar: bool = True
    wandb: bool = False
    wandb_project: str = "erci"
    wandb_mode: str = "offline"


@dataclass
class RunConfig:
    """The composed configuration of one training run."""

    algo: AlgoConfig = field(default_factory=AlgoConfig)
    buffer: BufferConfig = field(default_factory=BufferConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    profile: ProfileConfig = field(default_factory=ProfileConfig)
    logging: LoggingConfig = field(default_factory=LoggingConfig)
    causal: CausalConfig = field(default_factory=CausalConfig)
    seed: int = 0
    device: str = "auto"
    torch_threads: int = 1
    results_dir: str = "results/raw"
    run_dir: str | None = None
    # delete a run directory's results (finished or not) and train it again
    overwrite: bool = False


_SCHEMAS: dict[str, type] = {"AlgoConfig": AlgoConfig, "BufferConfig": BufferConfig, "EnvConfig": EnvConfig,
                             "ProfileConfig": ProfileConfig, "LoggingConfig": LoggingConfig,
                             "CausalConfig": CausalConfig}

ALGOS = ("ddpg", "td3")
BUFFERS = ("uniform", "per", "erci", "perci")
CAUSAL_BUFFERS = ("erci", "perci")  # the samplers that take causal weights
ENV_FAMILIES = ("gym", "highway")
STRENGTH_SCALES = ("outcome_sd", "none")
STRENGTH_SOURCES = ("causal", "shuffled", "zero", "warmup")
# run-directory suffix of each control (so a control never shares a directory with ERCI)
CONTROL_SUFFIX = {"shuffled": "_placebo", "zero": "_flat", "warmup": "_warmup"}
# Keys that change nothing for a sampler that does not use them (left out of its semantic config).
_CAUSAL_ONLY = ("eta", "temperature", "temp_capacity", "importance_sampling", "signed_strength",
                "strength_scale", "strengths", "weight_scope", "analyse_warmup", "stratified", "perci_mix")
# Keys added after runs were committed: at their default they are left out of the semantic
# config, so every earlier run (written without them) stays resumable and comparable.
_READING_DEFAULTS = {"buffer": {"weight_scope": "slots", "analyse_warmup": True, "stratified": True,
                                "perci_mix": "share"},
                     "causal": {"min_presence": 0.0}}
# The readings' choices, validated here and used by erci.replay.samplers (one source).
WEIGHT_SCOPES = ("slots", "refresh")
PERCI_MIXES = ("share", "dilute")
_PER_ONLY = ("alpha", "beta_start", "beta_end", "priority_eps")


def load_config(cfg: DictConfig | dict) -> RunConfig:
    """Merge a composed config onto the schema and validate it.

    Raises :class:`ConfigError` naming the key for unknown keys, wrong types and
    out-of-range values.
    """
    raw = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(cfg)
    raw = OmegaConf.masked_copy(raw, [k for k in raw if k != "hydra"]) if "hydra" in raw else raw
    unknown = _unknown_keys(OmegaConf.to_container(raw, resolve=False), RunConfig)
    if unknown:
        raise ConfigError(f"invalid config key '{unknown[0]}': not a known option"
                          + (f" (also unknown: {', '.join(unknown[1:])})" if len(unknown) > 1 else ""))
    try:
        merged = OmegaConf.merge(OmegaConf.structured(RunConfig), raw)
        run: RunConfig = OmegaConf.to_object(merged)  # type: ignore[assignment]
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "?"
        raise ConfigError(f"invalid config key '{key}': {exc.msg if hasattr(exc, 'msg') else exc}") from exc
    validate(run)
    return run


def _unknown_keys(node: Any, schema: type, prefix: str = "") -> list[str]:
    """Dotted keys present in ``node`` that the dataclass ``schema`` does not define
    (OmegaConf drops keys that were force-added onto a typed node, so check first)."""
    if not isinstance(node, dict):
        return []
    fields = {f.name: f for f in dataclasses.fields(schema)}
    out: list[str] = []
    for key, value in node.items():
        if key not in fields:
            out.append(f"{prefix}{key}")
            continue
        ftype = fields[key].type
        sub = _SCHEMAS.get(ftype if isinstance(ftype, str) else getattr(ftype, "__name__", ""))
        if sub is not None:
            out += _unknown_keys(value, sub, f"{prefix}{key}.")
    return out


def _check(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"invalid config key '{key}': {message}")


def check_choice(key: str, value: str, choices: tuple[str, ...]) -> None:
    """Refuse ``value`` unless it is one of ``choices``, naming ``key`` (the one message every
    caller gives: the CLI's validation, the causal provider, the public replay)."""
    _check(value in choices, key, f"must be one of {choices}, got {value!r}")


def validate(c: RunConfig) -> None:
    """Check ranges and cross-field constraints; raise ConfigError naming the key."""
    validate_algo(c.algo)
    validate_buffer(c.buffer, c.env.learning_starts)
    _check(c.algo.batch_size <= c.buffer.capacity, "algo.batch_size",
           f"batch size {c.algo.batch_size} is larger than buffer.capacity {c.buffer.capacity}")
    validate_env(c.env)
    p = c.profile
    _check(p.episodes > 0, "profile.episodes", f"must be > 0, got {p.episodes}")
    _check(p.checkpoint_every > 0, "profile.checkpoint_every", f"must be > 0, got {p.checkpoint_every}")
    validate_causal(c.causal)
    _check(c.seed >= 0, "seed", f"must be >= 0, got {c.seed}")
    _check(c.device in ("auto", "cpu", "cuda") or c.device.startswith("cuda:"), "device",
           f"must be auto, cpu or cuda[:N], got {c.device!r}")
    _check(c.torch_threads >= 0, "torch_threads", f"must be >= 0 (0 = torch default), got {c.torch_threads}")
    _check(c.logging.wandb_mode in ("online", "offline", "disabled"), "logging.wandb_mode",
           f"must be online, offline or disabled, got {c.logging.wandb_mode!r}")
    # checked here, not at wandb.init, so that the command is refused before any run file exists
    _check(not c.logging.wandb or importlib.util.find_spec("wandb") is not None, "logging.wandb",
           "wandb is not installed (pip install -e '.[wandb]')")


def validate_algo(a: AlgoConfig) -> None:
    """The ``algo.*`` keys' ranges."""
    _check(a.name in ALGOS, "algo.name", f"must be one of {ALGOS}, got {a.name!r}")
    _check(len(a.hidden_sizes) >= 1 and all(h > 0 for h in a.hidden_sizes), "algo.hidden_sizes",
           f"needs at least one positive layer size, got {a.hidden_sizes}")
    for key, val in (("actor_lr", a.actor_lr), ("critic_lr", a.critic_lr)):
        _check(val > 0 and math.isfinite(val), f"algo.{key}", f"must be > 0, got {val}")
    _check(0.0 <= a.gamma < 1.0, "algo.gamma", f"must lie in [0, 1), got {a.gamma}")
    _check(0.0 < a.tau <= 1.0, "algo.tau", f"must lie in (0, 1], got {a.tau}")
    _check(a.batch_size > 0, "algo.batch_size", f"must be > 0, got {a.batch_size}")
    _check(a.exploration_noise >= 0, "algo.exploration_noise", f"must be >= 0, got {a.exploration_noise}")
    _check(a.n_critics in (1, 2), "algo.n_critics", f"must be 1 (DDPG) or 2 (TD3), got {a.n_critics}")
    _check(a.policy_delay >= 1, "algo.policy_delay", f"must be >= 1, got {a.policy_delay}")
    _check(a.target_noise >= 0, "algo.target_noise", f"must be >= 0, got {a.target_noise}")
    _check(a.target_noise_clip >= 0, "algo.target_noise_clip", f"must be >= 0, got {a.target_noise_clip}")
    _check(a.gradient_steps >= 1, "algo.gradient_steps", f"must be >= 1, got {a.gradient_steps}")
    _check(a.td_priority in ("max", "mean"), "algo.td_priority", f"must be 'max' or 'mean', got {a.td_priority!r}")
    _check(not a.manual_backward or a.batched_critics, "algo.manual_backward",
           "the hand-derived backward is written for the stacked critics: set algo.batched_critics=true, "
           "or algo.manual_backward=false for autograd")


def validate_buffer(b: BufferConfig, learning_starts: int = 0) -> None:
    """The ``buffer.*`` keys' ranges and combinations: the replay's one validation, used by
    :func:`validate` and by the public replay (erci.api). ``learning_starts`` is the random
    warm-up's length (``env.learning_starts``), which the warm-up control weights."""
    check_choice("buffer.name", b.name, BUFFERS)
    _check(b.capacity > 0, "buffer.capacity", f"must be > 0, got {b.capacity}")
    _check(b.alpha >= 0, "buffer.alpha", f"must be >= 0, got {b.alpha}")
    _check(0 <= b.beta_start <= 1, "buffer.beta_start", f"must lie in [0, 1], got {b.beta_start}")
    _check(0 <= b.beta_end <= 1, "buffer.beta_end", f"must lie in [0, 1], got {b.beta_end}")
    _check(b.priority_eps > 0, "buffer.priority_eps", f"must be > 0, got {b.priority_eps}")
    _check(0 <= b.eta <= 1, "buffer.eta", f"must lie in [0, 1] (it is the largest mixing weight), got {b.eta}")
    _check(b.temperature > 0, "buffer.temperature", f"must be > 0, got {b.temperature}")
    check_choice("buffer.strength_scale", b.strength_scale, STRENGTH_SCALES)
    check_choice("buffer.strengths", b.strengths, STRENGTH_SOURCES)
    _check(b.strengths == "causal" or b.name in CAUSAL_BUFFERS, "buffer.strengths",
           f"a control ({b.strengths!r}) needs buffer=erci or buffer=perci, got buffer={b.name}")
    _check(b.strengths != "warmup" or learning_starts >= 1, "buffer.strengths",
           "the warm-up control weights the env.learning_starts random transitions: it needs "
           f"env.learning_starts >= 1, got {learning_starts}")
    check_choice("buffer.weight_scope", b.weight_scope, WEIGHT_SCOPES)
    check_choice("buffer.perci_mix", b.perci_mix, PERCI_MIXES)
    _check(b.perci_mix == "share" or b.name == "perci", "buffer.perci_mix",
           f"perci_mix={b.perci_mix!r} reads PERCI's mixing and needs buffer=perci, got buffer={b.name}")
    temp = b.temp_capacity
    _check(temp > 0, "buffer.temp_capacity", f"must be > 0, got {temp}")
    if b.name in CAUSAL_BUFFERS:
        _check(temp <= b.capacity, "buffer.temp_capacity",
               f"temporary buffer ({temp}) cannot exceed buffer.capacity ({b.capacity}): "
               "transitions would be overwritten before they are analysed")


def validate_env(e: EnvConfig) -> None:
    """The ``env.*`` keys' ranges."""
    _check(e.family in ENV_FAMILIES, "env.family", f"must be one of {ENV_FAMILIES}, got {e.family!r}")
    _check(bool(e.id), "env.id", "must be a gymnasium environment id")
    _check(e.learning_starts >= 0, "env.learning_starts", f"must be >= 0, got {e.learning_starts}")
    _check(e.max_episode_steps is None or e.max_episode_steps > 0, "env.max_episode_steps",
           f"must be > 0 or null, got {e.max_episode_steps}")


def validate_causal(k: CausalConfig) -> None:
    """The causal module's ``causal.*`` keys' ranges (used by :func:`validate` and erci.api)."""
    _check(k.ticc_window >= 1, "causal.ticc_window", f"must be >= 1, got {k.ticc_window}")
    _check(k.ticc_clusters >= 2, "causal.ticc_clusters", f"must be >= 2, got {k.ticc_clusters}")
    _check(k.ticc_sparsity >= 0, "causal.ticc_sparsity", f"must be >= 0, got {k.ticc_sparsity}")
    _check(k.ticc_switch_cost >= 0, "causal.ticc_switch_cost", f"must be >= 0, got {k.ticc_switch_cost}")
    _check(k.ticc_max_iter >= 1, "causal.ticc_max_iter", f"must be >= 1, got {k.ticc_max_iter}")
    _check(k.ticc_admm in ("vectorised", "fast_ticc"), "causal.ticc_admm",
           f"must be vectorised or fast_ticc, got {k.ticc_admm!r}")
    _check(k.n_tscf >= 2, "causal.n_tscf", f"must be >= 2, got {k.n_tscf}")
    _check(k.dtw_max_iter >= 1, "causal.dtw_max_iter", f"must be >= 1, got {k.dtw_max_iter}")
    _check(k.dtw_max_fit >= k.n_tscf, "causal.dtw_max_fit",
           f"must be >= causal.n_tscf ({k.n_tscf}), got {k.dtw_max_fit}")
    _check(k.dtw_radius is None or k.dtw_radius >= 1, "causal.dtw_radius", f"must be >= 1 or null, got {k.dtw_radius}")
    _check(k.dtw_impl in ("numba", "tslearn"), "causal.dtw_impl", f"must be numba or tslearn, got {k.dtw_impl!r}")
    _check(0 < k.alpha < 1, "causal.alpha", f"must lie in (0, 1), got {k.alpha}")
    _check(k.penalty_discount > 0, "causal.penalty_discount", f"must be > 0, got {k.penalty_discount}")
    _check(k.min_episodes >= 3, "causal.min_episodes", f"must be >= 3, got {k.min_episodes}")
    _check(0.0 <= k.min_presence < 0.5, "causal.min_presence",
           f"must lie in [0, 0.5) (a fraction of a refresh's episodes), got {k.min_presence}")


def n_episodes(c: RunConfig) -> int:
    """Episode budget of this run (per-environment values come from conf/profile_env/)."""
    return int(c.profile.episodes)


def semantic_dict(c: RunConfig) -> dict[str, Any]:
    """The part of the config that determines results (used to detect a mismatched resume)."""
    d = OmegaConf.to_container(OmegaConf.structured(c), resolve=True)
    assert isinstance(d, dict)
    for k in ("logging", "run_dir", "results_dir", "device", "torch_threads", "overwrite"):
        d.pop(k, None)
    d["algo"].pop("manual_backward", None)  # the same bits either way (tests/test_fast_update.py)
    d["profile"].pop("checkpoint_every", None)
    d["profile"].pop("seeds", None)
    # A uniform or PER run's results do not depend on the causal module's settings: leaving
    # them out lets options added to that module later keep such runs resumable and comparable.
    for group, defaults in _READING_DEFAULTS.items():
        for k, default in defaults.items():
            if k in d[group] and d[group][k] == default:
                d[group].pop(k)
    if c.buffer.name in ("uniform", "per"):
        d.pop("causal", None)
        for k in _CAUSAL_ONLY:
            d["buffer"].pop(k, None)
    if c.buffer.name == "uniform":
        for k in _PER_ONLY:
            d["buffer"].pop(k, None)
    return d


def buffer_label(c: RunConfig) -> str:
    """The replay variant's name in run directories and tables (``erci_placebo``,
    ``erci_flat`` for the controls, so they never share a directory with the real ERCI run)."""
    return c.buffer.name + CONTROL_SUFFIX.get(c.buffer.strengths, "")


SCHEMA_NAME = "erci_schema"


def register_schemas() -> None:
    """Register :class:`RunConfig` as the schema of the primary config (the first entry of
    conf/config.yaml's defaults), so every YAML option of a group is type-checked at
    composition and every schema key can be overridden from the CLI.

    It is stored outside any config group: a schema in a group (``env/base_env``) would be
    offered by ``--help`` and could be selected as if it were an environment."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=SCHEMA_NAME, node=RunConfig)


register_schemas()


# ----------------------------------------------------------------- command-line keys


def known_keys() -> list[str]:
    """Every settable key of the schema, dotted (``algo.actor_lr``, ``seed``, ...)."""
    out = []
    for f in fields(RunConfig):
        if f.name in _GROUP_TYPES:
            out += [f"{f.name}.{g.name}" for g in fields(_GROUP_TYPES[f.name])]
        out.append(f.name)
    return out


_GROUP_TYPES: dict[str, type] = {"algo": AlgoConfig, "buffer": BufferConfig, "env": EnvConfig,
                                 "profile": ProfileConfig, "logging": LoggingConfig, "causal": CausalConfig}
# fields that hold a free mapping: any key below them is the environment's business
_MAPPINGS = {("env", "kwargs"), ("env", "highway_config")}


def _similarity(a: str, b: str) -> float:
    """How alike two keys are, also with their words reordered (lr_actor / actor_lr)."""
    import difflib

    def words(s: str) -> str:
        return "_".join(sorted(s.split("_")))

    return max(difflib.SequenceMatcher(None, a, b).ratio(), difflib.SequenceMatcher(None, words(a), words(b)).ratio())


def closest_key(key: str) -> str | None:
    """The valid key most like ``key`` (within its group first), or None if none is close."""
    group, _, name = key.rpartition(".")
    pool = [k for k in known_keys() if k.rpartition(".")[0] == group] or known_keys()
    scored = sorted(((_similarity(name, k.rpartition(".")[2]) if group else _similarity(key, k), k) for k in pool),
                    reverse=True)
    return scored[0][1] if scored and scored[0][0] >= 0.6 else None


def unknown_override(overrides: list[str]) -> str | None:
    """The first command-line override that names no key of the schema, as the message
    to print (with the closest valid key), or None. Group selections (``algo=td3``),
    Hydra's own keys, appends (``+key=``), deletions and keys under a free mapping
    (``env.kwargs.*``) are left to Hydra."""
    keys = set(known_keys())
    for text in overrides:
        if "=" not in text or text.startswith(("+", "~", "-", "hydra")):
            continue
        key = text.split("=", 1)[0]
        if "/" in key or key in keys:
            continue
        parts = key.split(".")
        if len(parts) > 2 and (parts[0], parts[1]) in _MAPPINGS:
            continue
        hint = closest_key(key)
        return (f"invalid config key '{key}': no such key" + (f"; did you mean '{hint}'?" if hint else "")
                + " (python -m erci.train --help lists every key)")
    return None


def unused_keys(c: RunConfig, overrides: list[str]) -> list[str]:
    """The command-line keys the selected options ignore (PER's keys with a non-PER
    sampler, ERCI's with uniform or PER, causal.* without a causal sampler), as warnings."""
    out = []
    causal = c.buffer.name in ("erci", "perci")
    per = c.buffer.name in ("per", "perci")
    for text in overrides:
        key = text.lstrip("+").split("=", 1)[0]
        group, _, name = key.partition(".")
        if group == "buffer" and name in _CAUSAL_ONLY and not causal:
            out.append(f"{key} has no effect with buffer={c.buffer.name} (a key of ERCI/PERCI's causal mixture)")
        elif group == "buffer" and name in _PER_ONLY and not per:
            out.append(f"{key} has no effect with buffer={c.buffer.name} (a key of PER's priorities)")
        elif group == "causal" and not causal:
            out.append(f"{key} has no effect with buffer={c.buffer.name} (the causal module runs for ERCI/PERCI only)")
    return out
