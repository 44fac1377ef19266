"""stable-baselines3's TD3 on Pendulum-v1 with ERCI's replay buffer
(``erci.integrations.sb3.ERCIReplayBuffer``, ``pip install "erci[sb3]"``) or SB3's own.

Run as a script it trains and prints the returns (docs/library.md has the measurement):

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

from erci.integrations.sb3 import ERCIReplayBuffer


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
