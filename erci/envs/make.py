"""Build the study's environments with one interface: flat float32 observations and
actions rescaled to [-1, 1], so agents and replay never see environment specifics."""

from __future__ import annotations

import contextlib
import copy
import functools
import logging
import signal
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import FlattenObservation, RescaleAction, TransformObservation

from erci.config import ConfigError, EnvConfig

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EnvSpec:
    """What the agent needs to know about an environment."""

    obs_dim: int
    act_dim: int
    env_id: str
    max_episode_steps: int | None


# Out-of-date ids accepted on purpose: the only version of the paper's time (highway-env
# 1.8-1.10 ship racetrack-v0 alone), for measuring it beside today's (docs/protocol.md,
# "Racetrack: v0 or v1"). Every other out-of-date id is refused.
PAPER_ERA_IDS = frozenset({"racetrack-v0"})


def make_env(cfg: EnvConfig, exact_speedups: bool = True) -> gym.Env:
    """Create the environment described by ``cfg``.

    highway-env environments are configured through ``config=`` at construction (its
    ``configure`` replaces a top-level key whole, so the config files carry the full
    ``action`` dict). An out-of-date version id (one gymnasium would only warn about) is
    an error, before the environment is built, so it cannot slip into a study unnoticed. Exact speed-ups are
    installed in them, the same numbers bit for bit (tests/test_highway_speedups.py): the
    kinematics and occupancy-grid observations without pandas (erci/envs/highway/obs.py); the
    road's decision pass, neighbour searches, collision pairs and right-of-way predictions
    computed once (erci/envs/highway/road.py); closest-lane searches that skip lanes which
    cannot be the closest (erci/envs/highway/network.py). ``exact_speedups=False`` keeps the
    library's own code, for comparisons.
    """
    env_id = cfg.fast_id if cfg.fast and cfg.fast_id else cfg.id
    kwargs: dict[str, Any] = dict(cfg.kwargs)
    if cfg.max_episode_steps is not None:
        kwargs["max_episode_steps"] = cfg.max_episode_steps
    if cfg.family == "highway":
        import highway_env  # noqa: F401  (registers the ids)

        import erci.envs.intersection  # noqa: F401  (registers erci/intersection-v2)

        kwargs["config"] = copy.deepcopy(dict(cfg.highway_config))
    if env_id not in gym.registry:
        raise ConfigError(f"invalid config key 'env.id': unknown environment id {env_id!r} (env={cfg.name})")
    # Refused before it is built: building some out-of-date ids changes the process (the
    # library's Intersection sets attributes on the class of every environment's traffic).
    # The test is gymnasium's own, which gym.make would only have warned about.
    from gymnasium.envs.registration import find_highest_version, parse_env_id

    ns, name, version = parse_env_id(env_id)
    latest = find_highest_version(ns, name)
    if version is not None and latest is not None and latest > version and env_id not in PAPER_ERA_IDS:
        raise ConfigError(f"invalid config key 'env.id': {env_id} is deprecated by its library: the environment "
                          f"{env_id} is out of date; its latest version is v{latest}")
    env = gym.make(env_id, **kwargs)
    if cfg.family == "highway" and exact_speedups:
        from erci.envs.highway import obs as highway_obs
        from erci.envs.highway import road as highway_road

        highway_obs.install(env)
        highway_road.install(env)
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ConfigError(f"invalid config key 'env.id': {env_id} has a {type(env.action_space).__name__} "
                          "action space; DDPG/TD3 need continuous (Box) actions")
    if len(env.observation_space.shape or ()) != 1:
        env = FlattenObservation(env)
    low, high = env.action_space.low, env.action_space.high
    if not (np.allclose(low, -1.0) and np.allclose(high, 1.0)):
        ones = np.ones(low.shape, dtype=np.float32)
        env = RescaleAction(env, -ones, ones)
    if env.observation_space.dtype != np.float32:
        box = env.observation_space
        env = TransformObservation(
            env, lambda o: np.asarray(o, dtype=np.float32),
            gym.spaces.Box(box.low.astype(np.float32), box.high.astype(np.float32), dtype=np.float32),
        )
    return env


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1)


def _worker_env(cfg: EnvConfig) -> gym.Env:
    """The worker's environment. Ctrl-C and a scheduler's SIGTERM/SIGUSR1 reach the whole
    process group; the worker ignores them so the learner can finish its episode, write the
    checkpoint and close the worker itself (it is a daemon: it dies with the learner)."""
    for s in _STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    return make_env(cfg)


class SubprocessEnv:
    """One environment in a worker process (gymnasium's AsyncVectorEnv of one), so that a
    step can be computed while the learner runs its gradient steps (``env.async_step``).

    Same interface as the in-process environment for what the training loop uses, plus
    ``step_async``/``step_wait``. The worker builds its environment with ``make_env`` from
    the same config and is reset with the same seeds, so its steps are the same.
    """

    def __init__(self, cfg: EnvConfig) -> None:
        # AsyncVectorEnv also calls the worker's factory once in this process, to read the
        # spaces: keep the learner's own stop handlers (erci.run.preemption) in place
        handlers = {s: signal.getsignal(s) for s in _STOP_SIGNALS}
        try:
            # spawn, not fork: the learner process holds torch's thread pools
            self.vec = gym.vector.AsyncVectorEnv([functools.partial(_worker_env, cfg)], context="spawn")
        finally:
            for s, h in handlers.items():
                if h is not None:
                    with contextlib.suppress(ValueError):  # not the main thread: nothing was set
                        signal.signal(s, h)
        self.observation_space = self.vec.single_observation_space
        self.action_space = self.vec.single_action_space

    def reset(self, seed: int) -> tuple[np.ndarray, dict]:
        obs, info = self.vec.reset(seed=[seed])
        return obs[0], info

    def step_async(self, action: np.ndarray) -> None:
        self.vec.step_async(np.asarray(action)[None])

    def step_wait(self) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.vec.step_wait()
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.step_async(action)
        return self.step_wait()

    def close(self) -> None:
        self.vec.close()


def env_spec(env: gym.Env, env_id: str) -> EnvSpec:
    obs_shape = env.observation_space.shape
    act_shape = env.action_space.shape
    assert obs_shape is not None and act_shape is not None
    max_steps = env.spec.max_episode_steps if env.spec is not None else None
    return EnvSpec(int(np.prod(obs_shape)), int(np.prod(act_shape)), env_id, max_steps)


def episode_seed(run_seed: int, episode: int) -> int:
    """Seed of one episode's reset: a pure function of (run seed, episode) so a resumed
    run resets its environment exactly as the uninterrupted one did."""
    return int(np.random.SeedSequence([run_seed, episode]).generate_state(1)[0])
