"""ERCI replay for stable-baselines3's TD3 and DDPG: a ``ReplayBuffer`` subclass.

    from sb3_erci import ERCIReplayBuffer      # with scripts/examples on sys.path
    model = TD3("MlpPolicy", env, replay_buffer_class=ERCIReplayBuffer,
                replay_buffer_kwargs={"max_episodes": 60, "episode_length": 200})

SB3's TD3 and DDPG call only ``add`` and ``sample`` on their buffer and minimise an
unweighted TD loss, which is ERCI as the paper runs it (no importance weights, no TD
priorities). PERCI needs both, the loss weighted by the batch's importance weights and
the |TD errors| handed back, so it would need SB3's ``train()`` rewritten: the adapter
refuses it. One environment only (``n_envs=1``): the causal module reads whole episodes.

Run as a script it trains TD3 on Pendulum-v1 with this buffer or SB3's own and prints
the returns (docs/library.md has the measurement):

    .venv/bin/python scripts/examples/sb3_erci.py --buffer erci --episodes 60 --out /tmp/sb3-erci
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from erci.causal import CausalConfig, CausalReplay


class ERCIReplayBuffer(ReplayBuffer):
    """An SB3 replay buffer that stores and samples through :class:`erci.causal.CausalReplay`.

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


def train(buffer: str = "erci", episodes: int = 60, episode_length: int = 200, refreshes: int = 4,
          learning_starts: int = 1000, batch_size: int = 256, hidden: int = 256, seed: int = 0,
          out: Path | None = None) -> tuple[Any, dict[str, Any]]:
    """Train SB3's TD3 on Pendulum-v1 with ERCI's buffer (``buffer="erci"``) or SB3's own
    (``"sb3"``), SB3's other settings at their defaults; return the model and a summary."""
    import gymnasium as gym
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    env = gym.make("Pendulum-v1", max_episode_steps=episode_length)
    act_dim = env.action_space.shape[0]
    records = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        records = out / "causal_records.jsonl"
        records.unlink(missing_ok=True)  # a fresh run: the replay appends one line per analysis
    kwargs: dict[str, Any] = {}
    if buffer == "erci":
        kwargs = {"replay_buffer_class": ERCIReplayBuffer, "replay_buffer_kwargs": {
            "max_episodes": episodes, "episode_length": episode_length, "refreshes": refreshes, "seed": seed,
            "records_path": records}}
    model = TD3("MlpPolicy", env, learning_starts=learning_starts, batch_size=batch_size,
                action_noise=NormalActionNoise(np.zeros(act_dim), 0.1 * np.ones(act_dim)),
                policy_kwargs={"net_arch": [hidden, hidden]}, seed=seed, device="cpu", **kwargs)
    t0 = time.perf_counter()
    model.learn(total_timesteps=episodes * episode_length)
    returns = [float(e["r"]) for e in model.ep_info_buffer]  # SB3's Monitor: the last 100 episodes
    summary: dict[str, Any] = {"buffer": buffer, "seed": seed, "episodes": episodes,
                               "wall_s": round(time.perf_counter() - t0, 1)}
    buf = model.replay_buffer
    if isinstance(buf, ERCIReplayBuffer):
        summary.update({"temp_capacity": buf.replay.temp_capacity, "analyses": buf.replay.n_analyses,
                        "refreshes": buf.replay.n_refreshes,
                        "fallbacks": [a["fallback"] for a in buf.replay.analyses], "final_mu": buf.replay.mu})
    summary.update({"returns": [round(r, 1) for r in returns],
                    "first10_return": float(np.mean(returns[:10])), "last10_return": float(np.mean(returns[-10:]))})
    if out is not None:
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return model, summary


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """The command line of :func:`train`; prints and returns the summary."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--buffer", choices=("erci", "sb3"), default="erci")
    ap.add_argument("--episodes", type=int, default=60)
    ap.add_argument("--episode-length", type=int, default=200)
    ap.add_argument("--refreshes", type=int, default=4)
    ap.add_argument("--learning-starts", type=int, default=1000)
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--hidden", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="directory for causal_records.jsonl, summary.json")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)  # one thread: faster for networks this small, and reproducible
    _, summary = train(args.buffer, args.episodes, args.episode_length, args.refreshes, args.learning_starts,
                       args.batch_size, args.hidden, args.seed, args.out)
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
