"""ERCI replay in a training loop of your own: a minimal TD3 on Pendulum-v1.

Nothing here comes from erci/ but the replay (``erci.api.CausalReplay``): the agent, the
loop and the logging are what a user's own code would be. docs/library.md walks through it.

    .venv/bin/python scripts/examples/erci_in_your_loop.py --out /tmp/erci-example

writes ``episodes.csv`` (return, mu and the causal weights' statistics per episode),
``causal_records.jsonl`` (one record per causal analysis: TSCFs, PAG, DAG, strengths; the
same records as ``python -m erci.train`` writes, so ``python -m erci.explain`` reads the
directory too) and ``summary.json``.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from erci.api import CausalConfig, CausalReplay
from erci.replay import Batch


def mlp(inputs: int, outputs: int, hidden: int) -> nn.Sequential:
    """Two hidden ReLU layers: the usual TD3 network."""
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                         nn.Linear(hidden, outputs))


class TD3:
    """Fujimoto et al. (2018) in a few lines: twin critics, target policy smoothing, delayed
    actor updates, Polyak targets. Actions are in [-1, 1]."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int = 256, lr: float = 3e-4, gamma: float = 0.99,
                 tau: float = 0.005, target_noise: float = 0.2, noise_clip: float = 0.5,
                 policy_delay: int = 2) -> None:
        self.actor = nn.Sequential(mlp(obs_dim, act_dim, hidden), nn.Tanh())
        self.critics = nn.ModuleList([mlp(obs_dim + act_dim, 1, hidden) for _ in range(2)])
        self.actor_target, self.critics_target = copy.deepcopy(self.actor), copy.deepcopy(self.critics)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=lr)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=lr)
        self.gamma, self.tau, self.policy_delay = gamma, tau, policy_delay
        self.target_noise, self.noise_clip = target_noise, noise_clip
        self.updates = 0

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.actor(torch.as_tensor(obs, dtype=torch.float32)).numpy()

    def update(self, batch: Batch) -> np.ndarray:
        """One gradient step on a replay batch; returns |TD error| per transition (the larger of
        the two critics'), which PERCI's priorities need."""
        with torch.no_grad():
            noise = (torch.randn_like(batch.actions) * self.target_noise).clamp(-self.noise_clip, self.noise_clip)
            next_a = (self.actor_target(batch.next_obs) + noise).clamp(-1.0, 1.0)
            next_sa = torch.cat([batch.next_obs, next_a], 1)
            next_q = torch.min(*[q(next_sa).squeeze(1) for q in self.critics_target])
            target = batch.rewards + self.gamma * (1.0 - batch.terminated) * next_q
        sa = torch.cat([batch.obs, batch.actions], 1)
        td = [q(sa).squeeze(1) - target for q in self.critics]
        # the replay's importance weights (ones for ERCI unless importance_sampling is on)
        loss = sum((batch.weights * d.pow(2)).mean() for d in td)
        self.critic_opt.zero_grad()
        loss.backward()
        self.critic_opt.step()
        self.updates += 1
        if self.updates % self.policy_delay == 0:
            actor_loss = -self.critics[0](torch.cat([batch.obs, self.actor(batch.obs)], 1)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            with torch.no_grad():
                for net, target_net in ((self.actor, self.actor_target), (self.critics, self.critics_target)):
                    for p, tp in zip(net.parameters(), target_net.parameters(), strict=True):
                        tp.mul_(1.0 - self.tau).add_(self.tau * p)
        return torch.max(td[0].abs(), td[1].abs()).detach().numpy()


def main(argv: list[str] | None = None) -> dict:
    """Train, write the run's files under --out, and return its summary."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="directory for episodes.csv, causal_records.jsonl")
    ap.add_argument("--episodes", type=int, default=60)
    ap.add_argument("--episode-length", type=int, default=200, help="Pendulum's time limit (its default: 200)")
    ap.add_argument("--refreshes", type=int, default=4, help="causal analyses over the run")
    ap.add_argument("--variant", choices=("erci", "perci"), default="erci")
    ap.add_argument("--learning-starts", type=int, default=1000, help="random actions before learning")
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--hidden", type=int, default=256)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    torch.set_num_threads(1)  # one thread: faster for networks this small, and reproducible
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    records = args.out / "causal_records.jsonl"
    records.unlink(missing_ok=True)  # a fresh run: the replay appends one line per analysis

    env = gym.make("Pendulum-v1", max_episode_steps=args.episode_length)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    scale = float(env.action_space.high[0])  # the agent acts in [-1, 1]; Pendulum's torque is [-2, 2]
    agent = TD3(obs_dim, act_dim, hidden=args.hidden)
    replay = CausalReplay(obs_dim, act_dim, max_episodes=args.episodes, variant=args.variant,
                          episode_length=args.episode_length, refreshes=args.refreshes,
                          causal=CausalConfig(), seed=args.seed, records_path=records)
    print(f"{args.variant}: {replay.temp_capacity} transitions per causal analysis, "
          f"about {replay.temp_capacity // args.episode_length} episodes each")

    rows, steps, t0 = [], 0, time.perf_counter()
    for ep in range(args.episodes):
        obs, _ = env.reset(seed=args.seed * 100_000 + ep)
        ep_return, done = 0.0, False
        while not done:
            if steps < args.learning_starts:
                action = rng.uniform(-1.0, 1.0, act_dim).astype(np.float32)
            else:
                action = np.clip(agent.act(obs) + 0.1 * rng.standard_normal(act_dim), -1.0, 1.0).astype(np.float32)
            next_obs, reward, terminated, truncated, _ = env.step(action * scale)
            # the episode and step are counted from the flags; a refresh runs inside this call
            replay.add(obs, action, float(reward), next_obs, terminated, truncated)
            steps += 1
            if steps >= args.learning_starts:
                batch = replay.sample(args.batch_size)
                replay.update_priorities(batch.indices, agent.update(batch))
            obs, ep_return, done = next_obs, ep_return + float(reward), terminated or truncated
        stats = replay.stats()
        rows.append({"episode": ep, "return": round(ep_return, 3), "mu": round(replay.mu, 4),
                     "causal_refreshes": int(stats["causal_refreshes"]),
                     "failed_refreshes": int(stats["failed_refreshes"]), "causal_ess": round(stats["causal_ess"], 4)})
        print(", ".join(f"{k} {v}" for k, v in rows[-1].items()), flush=True)

    with open(args.out / "episodes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    returns = [r["return"] for r in rows]
    summary = {"variant": args.variant, "episodes": args.episodes, "env_steps": steps,
               "temp_capacity": replay.temp_capacity, "analyses": replay.n_analyses,
               "refreshes": replay.n_refreshes, "fallbacks": [a["fallback"] for a in replay.analyses],
               "first10_return": float(np.mean(returns[:10])), "last10_return": float(np.mean(returns[-10:])),
               "wall_s": round(time.perf_counter() - t0, 1)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
