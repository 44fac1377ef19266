"""ERCI replay for stable-baselines3's TD3 and DDPG: a ``ReplayBuffer`` subclass.

    pip install "erci[sb3]"        # or: pip install stable-baselines3
    from erci.integrations.sb3 import ERCIReplayBuffer
    model = TD3("MlpPolicy", env, replay_buffer_class=ERCIReplayBuffer,
                replay_buffer_kwargs={"max_episodes": 60, "episode_length": 200})

SB3's TD3 and DDPG call only ``add`` and ``sample`` on their buffer and minimise an
unweighted TD loss, which is ERCI as the paper runs it (no importance weights, no TD
priorities). PERCI needs both, the loss weighted by the batch's importance weights and
the |TD errors| handed back, so it would need SB3's ``train()`` rewritten: the buffer
refuses it. One environment only (``n_envs=1``): the causal module reads whole episodes.
``scripts/examples/sb3_erci.py`` trains TD3 on Pendulum-v1 with it (docs/library.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

try:
    from gymnasium import spaces
    from stable_baselines3.common.buffers import BaseBuffer, ReplayBuffer
    from stable_baselines3.common.type_aliases import ReplayBufferSamples
    from stable_baselines3.common.vec_env import VecNormalize
except ImportError as exc:  # the optional extra is missing: say how to get it
    raise ImportError("erci.integrations.sb3 needs stable-baselines3: pip install \"erci[sb3]\" "
                      f"(or pip install stable-baselines3); {exc}") from exc

from erci.api import CausalConfig, CausalReplay

__all__ = ["ERCIReplayBuffer"]


class ERCIReplayBuffer(ReplayBuffer):
    """An SB3 replay buffer that stores and samples through :class:`erci.api.CausalReplay`.

    SB3 passes the first six arguments; ``max_episodes`` (the run's episodes: SB3's
    ``total_timesteps`` over the episode length) and the other keywords come from
    ``replay_buffer_kwargs`` and are CausalReplay's (``episode_length``, ``temp_capacity``,
    ``refreshes``, ``eta``, ``temperature``, ``weight_scope``, ``temp_start``, ...).
    ``handle_timeout_termination`` keeps SB3's meaning: a time-limit end (``TimeLimit.truncated``)
    ends the episode without cutting the bootstrap."""

    def __init__(self, buffer_size: int, observation_space: spaces.Space, action_space: spaces.Space,
                 device: torch.device | str = "auto", n_envs: int = 1, optimize_memory_usage: bool = False,
                 handle_timeout_termination: bool = True, *, max_episodes: int,
                 causal: CausalConfig | None = None, seed: int = 0, **erci: Any) -> None:
        if n_envs != 1:
            raise ValueError(f"n_envs: ERCIReplayBuffer takes one environment, got {n_envs} (the causal "
                             "module rebuilds whole episodes, which interleaved environments would mix)")
        if erci.get("variant", "erci") != "erci" or erci.get("importance_sampling", False):
            raise ValueError("variant: SB3's TD3/DDPG neither weight their loss nor report TD errors, so only "
                             "ERCI without importance sampling fits them (PERCI needs both)")
        for name, space in (("observation_space", observation_space), ("action_space", action_space)):
            if not isinstance(space, spaces.Box) or len(space.shape) != 1:
                raise ValueError(f"{name}: ERCIReplayBuffer stores flat Box spaces, got {space}")
        # BaseBuffer, not ReplayBuffer.__init__: the transitions live in CausalReplay's storage,
        # so SB3's own arrays are never allocated
        BaseBuffer.__init__(self, buffer_size, observation_space, action_space, device, n_envs=n_envs)
        self.optimize_memory_usage = optimize_memory_usage  # nothing to optimise: obs are stored once
        self.handle_timeout_termination = handle_timeout_termination
        self.replay = CausalReplay(observation_space.shape[0], action_space.shape[0], max_episodes,
                                   capacity=buffer_size, causal=causal, seed=seed, **erci)

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray, reward: np.ndarray,
            done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """SB3's call per environment step (arrays of one environment): store the transition;
        an episode ends at ``done``, its bootstrap is cut unless the end is a time limit."""
        end = bool(done[0])
        timeout = self.handle_timeout_termination and bool(infos[0].get("TimeLimit.truncated", False))
        self.replay.add(np.asarray(obs).reshape(-1), np.asarray(action).reshape(-1), float(np.asarray(reward)[0]),
                        np.asarray(next_obs).reshape(-1), end and not timeout, end and timeout)
        self.pos, self.full = self.replay.storage.ptr, len(self.replay) == self.buffer_size

    def size(self) -> int:
        return len(self.replay)

    def reset(self) -> None:
        raise NotImplementedError("ERCIReplayBuffer cannot be emptied in place: build a new one")

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        """A batch drawn by ERCI's sampler (the generator seeded by ``seed``, not numpy's global)."""
        return self._get_samples(self.replay.draw(batch_size)[0], env)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        s = self.replay.storage
        data = (self._normalize_obs(s.obs[batch_inds], env), s.actions[batch_inds],
                self._normalize_obs(s.next_obs(batch_inds), env), s.terminated[batch_inds].reshape(-1, 1),
                self._normalize_reward(s.rewards[batch_inds].reshape(-1, 1), env))
        return ReplayBufferSamples(*tuple(map(self.to_torch, data)))
