"""TD3 (Fujimoto et al. 2018), with DDPG (Lillicrap et al. 2015) as a special case.

DDPG = TD3 with ``n_critics=1``, ``target_noise=0`` and ``policy_delay=1`` (as in
stable-baselines3); there is one update rule, not two copies. The agent takes batches
and returns TD errors; it knows nothing of environments or samplers.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from erci.agents.networks import Actor, CriticList, EnsembleCritics
from erci.agents.optim import LeanAdam
from erci.config import AlgoConfig
from erci.replay.storage import Batch


@dataclass
class UpdateInfo:
    """What one gradient step reports: per-sample |TD error| (for PER) and losses."""

    td_abs: np.ndarray
    critic_loss: float
    actor_loss: float | None


def algo_flags(cfg: AlgoConfig) -> AlgoConfig:
    """Apply DDPG's flags on top of a config: DDPG *is* TD3 with these three switches."""
    if cfg.name == "ddpg":
        cfg = copy.copy(cfg)
        cfg.n_critics, cfg.target_noise, cfg.policy_delay = 1, 0.0, 1
    return cfg


class TD3Agent:
    """Actor, critics, their target copies and optimisers, plus the update rule."""

    def __init__(self, obs_dim: int, act_dim: int, cfg: AlgoConfig, device: torch.device) -> None:
        self.cfg = algo_flags(cfg)
        self.device = device
        self.actor = Actor(obs_dim, act_dim, self.cfg.hidden_sizes).to(device)
        critic_cls = EnsembleCritics if self.cfg.batched_critics else CriticList
        self.critics = critic_cls(obs_dim, act_dim, self.cfg.hidden_sizes, self.cfg.n_critics).to(device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critics_target = copy.deepcopy(self.critics).requires_grad_(False)
        # The fused Adam kernel (one pass over all parameters) is ~3x faster than the
        # per-tensor loop on CPU and computes the same update; LeanAdam also skips the
        # optimizer's per-call Python set-up, which costs as much as the kernel here.
        if self.cfg.fused_adam:
            self.actor_opt = LeanAdam(self.actor.parameters(), lr=self.cfg.actor_lr)
            self.critic_opt = LeanAdam(self.critics.parameters(), lr=self.cfg.critic_lr)
        else:
            self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=self.cfg.actor_lr)
            self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=self.cfg.critic_lr)
        self.n_updates = 0
        # algo.manual_backward: both steps form their gradients without autograd (the same
        # bits: EnsembleCritics.set_grads, Actor.set_grads), which exists for the stacked
        # critics only; otherwise, and for the textbook CriticList, through autograd.
        if self.cfg.manual_backward and not isinstance(self.critics, EnsembleCritics):
            raise ValueError("algo.manual_backward needs algo.batched_critics=true (the hand-derived "
                             "backward is written for the stacked critics)")
        self.manual_backward = bool(self.cfg.manual_backward)
        # (target, online) parameter lists for the Polyak step, gathered once: the
        # parameters are updated in place, so these lists stay valid (also after loading)
        self._polyak = [(list(self.actor_target.parameters()), list(self.actor.parameters())),
                        (list(self.critics_target.parameters()), list(self.critics.parameters()))]

    @torch.inference_mode()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Greedy action in [-1, 1] for one observation (exploration noise is the loop's job)."""
        o = torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(0)
        return self.actor(o).squeeze(0).cpu().numpy()

    def update(self, batch: Batch) -> UpdateInfo:
        """One gradient step of the critics and, every ``policy_delay`` steps, the actor."""
        c = self.cfg

        # 1. Target: y = r + gamma * (1 - terminated) * min_j Q'_j(s', a'), where the
        #    target action is smoothed with clipped Gaussian noise (TD3 only). Only true
        #    termination cuts the bootstrap: a time-limit truncation still bootstraps,
        #    because the state after it has a value the agent simply did not see.
        with torch.no_grad():
            next_action = self.actor_target(batch.next_obs)
            if c.target_noise > 0:
                noise = (torch.randn_like(next_action) * c.target_noise).clamp(
                    -c.target_noise_clip, c.target_noise_clip)
                next_action = (next_action + noise).clamp(-1.0, 1.0)
            q_next = self.critics_target(batch.next_obs, next_action).min(dim=0).values
            target = batch.rewards + c.gamma * (1.0 - batch.terminated) * q_next

        # 2. Critic step on the importance-weighted squared TD error (the weights are
        #    ones for uniform replay, so this is the ordinary MSE there).
        if self.manual_backward:
            q, inputs = self.critics.forward_keeping_inputs(batch.obs, batch.actions)
        else:
            q = self.critics(batch.obs, batch.actions)  # (n_critics, batch)
        td = q - target.unsqueeze(0)
        weights = batch.weights.unsqueeze(0)
        critic_loss = (weights * td.pow(2)).mean(dim=1).sum()
        if self.manual_backward:
            # The same gradients, computed without the autograd engine: d loss / d q as
            # autograd derives it (the mean's 1/B, times the weight, times pow's 2 * td,
            # in that order), then the critics' own backward.
            grad_q = torch.ones_like(td).div_(td.shape[1]).mul_(weights).mul_(2.0 * td)
            self.critics.set_grads(grad_q, inputs)
        else:
            self.critic_opt.zero_grad(set_to_none=True)
            critic_loss.backward()
        self.critic_opt.step()

        # 3. Delayed actor step: ascend Q_1(s, pi(s)); then move the targets by Polyak
        #    averaging. DDPG has policy_delay = 1, so it does this every step.
        self.n_updates += 1
        actor_loss_value: float | None = None
        if self.n_updates % c.policy_delay == 0:
            if self.manual_backward:
                # d loss / d q1 as autograd derives it: the negation's -1, then the mean's 1/B
                action, actor_inputs = self.actor.forward_keeping_inputs(batch.obs)
                q1, critic_inputs = self.critics.q1_keeping_inputs(batch.obs, action)
                actor_loss = -q1.mean()
                grad_q1 = torch.full_like(q1, -1.0).div_(q1.shape[0])
                self.actor.set_grads(self.critics.q1_action_grad(grad_q1, critic_inputs, action.shape[1]),
                                     action, actor_inputs)
            else:
                # With stacked critics the critic's weights are detached, so backward computes
                # gradients for the actor only (the actor's gradient is the same; the critic's
                # would be discarded by its next zero_grad anyway).
                actor_loss = -self.critics.q1(batch.obs, self.actor(batch.obs),
                                              detach_params=c.batched_critics).mean()
                self.actor_opt.zero_grad(set_to_none=True)
                actor_loss.backward()
            self.actor_opt.step()
            actor_loss_value = float(actor_loss.detach())
            with torch.no_grad():
                for dst, src in self._polyak:
                    torch._foreach_lerp_(dst, src, c.tau)

        # PER's priority for a TD3 sample: the larger of the twin critics' |TD errors|
        # (a transition is informative when either critic is wrong about it).
        td_abs = td.detach().abs()
        td_abs = td_abs.max(dim=0).values if c.td_priority == "max" else td_abs.mean(dim=0)
        return UpdateInfo(td_abs.cpu().numpy(), float(critic_loss.detach()), actor_loss_value)

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critics": self.critics.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critics_target": self.critics_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "n_updates": self.n_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critics.load_state_dict(state["critics"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critics_target.load_state_dict(state["critics_target"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.n_updates = int(state["n_updates"])

