"""The optimised update paths compute the straightforward update, to float tolerance."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from erci.agents.td3 import TD3Agent
from erci.config import AlgoConfig
from erci.replay.storage import Batch
from tests.conftest import torch_threads


def _batch(obs_dim: int, act_dim: int, n: int = 256, seed: int = 0) -> Batch:
    g = torch.Generator().manual_seed(seed)
    return Batch(torch.randn(n, obs_dim, generator=g), torch.rand(n, act_dim, generator=g) * 2 - 1,
                 torch.randn(n, generator=g), torch.randn(n, obs_dim, generator=g),
                 (torch.rand(n, generator=g) < 0.1).float(), torch.rand(n, generator=g) + 0.5, np.arange(n))


def _pair(name: str, batched: bool, fused: bool) -> tuple[TD3Agent, TD3Agent]:
    obs_dim, act_dim = 11, 3
    base = AlgoConfig(name=name, n_critics=2 if name == "td3" else 1, policy_delay=2 if name == "td3" else 1,
                      target_noise=0.2 if name == "td3" else 0.0)
    torch.manual_seed(0)
    ref = TD3Agent(obs_dim, act_dim, dataclasses.replace(base, batched_critics=False, fused_adam=False,
                                                         manual_backward=False), torch.device("cpu"))
    fast = TD3Agent(obs_dim, act_dim, dataclasses.replace(base, batched_critics=batched, fused_adam=fused,
                                                          manual_backward=batched), torch.device("cpu"))
    fast.actor.load_state_dict(ref.actor.state_dict())
    fast.actor_target.load_state_dict(ref.actor_target.state_dict())
    if batched:
        fast.critics.load_stacked(ref.critics.stacked_state())
        fast.critics_target.load_stacked(ref.critics_target.stacked_state())
    else:
        fast.critics.load_state_dict(ref.critics.state_dict())
        fast.critics_target.load_state_dict(ref.critics_target.state_dict())
    return ref, fast


def _critic_params(agent: TD3Agent) -> list[torch.Tensor]:
    c = agent.critics
    if hasattr(c, "stacked_state"):
        return [t for pair in c.stacked_state() for t in pair]
    return [t.detach() for layer in c.layers for t in (layer.weight, layer.bias)]


@pytest.mark.parametrize("name", ["td3", "ddpg"])
@pytest.mark.parametrize("batched,fused", [(True, True), (True, False), (False, True)])
def test_fast_paths_match_the_textbook_update(name: str, batched: bool, fused: bool):
    ref, fast = _pair(name, batched, fused)
    for step in range(4):  # covers delayed actor steps and target updates
        batch = _batch(11, 3, seed=step)
        torch.manual_seed(100 + step)  # same target-smoothing noise for both
        a = ref.update(batch)
        torch.manual_seed(100 + step)
        b = fast.update(batch)
        assert a.critic_loss == pytest.approx(b.critic_loss, rel=1e-5, abs=1e-6)
        assert (a.actor_loss is None) == (b.actor_loss is None)
        if a.actor_loss is not None:
            assert a.actor_loss == pytest.approx(b.actor_loss, rel=1e-5, abs=1e-6)
        np.testing.assert_allclose(a.td_abs, b.td_abs, rtol=1e-4, atol=1e-5)
    for p, q in zip(ref.actor.parameters(), fast.actor.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-6)
    for p, q in zip(_critic_params(ref), _critic_params(fast), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-6)


def test_lean_adam_steps_equal_torch_adam_bit_for_bit():
    from erci.agents.networks import EnsembleCritics
    from erci.agents.optim import LeanAdam

    torch.manual_seed(0)
    a = EnsembleCritics(5, 2, [16, 16], 2)
    b = EnsembleCritics(5, 2, [16, 16], 2)
    b.load_state_dict(a.state_dict())
    ref, lean = torch.optim.Adam(a.parameters(), lr=1e-2, fused=True), LeanAdam(b.parameters(), lr=1e-2)
    for step in range(6):
        grads = [torch.randn_like(p) for p in a.parameters()]
        for pa, pb, g in zip(a.parameters(), b.parameters(), grads, strict=True):
            pa.grad, pb.grad = g.clone(), g.clone()
        ref.step()
        lean.step()
        if step == 2:  # a checkpoint round trip in the middle
            state = lean.state_dict()
            lean = LeanAdam(b.parameters(), lr=1e-2)
            lean.load_state_dict(state)
        for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
            assert torch.equal(pa, pb)
    assert float(ref.state[next(a.parameters())]["step"]) == 6


def _all_params(agent: TD3Agent) -> list[torch.Tensor]:
    """Every parameter of the agent's four networks, copied."""
    return [p.detach().clone() for mod in (agent.actor, agent.critics, agent.actor_target, agent.critics_target)
            for p in mod.parameters()]


def _assert_bit_identical(ref: tuple[list[np.ndarray], list[torch.Tensor]],
                          new: tuple[list[np.ndarray], list[torch.Tensor]]) -> None:
    for a, b in zip(ref[0], new[0], strict=True):
        assert a.shape == b.shape and np.array_equal(a, b)
    for p, q in zip(ref[1], new[1], strict=True):
        assert torch.equal(p, q)


def _module_form_actor(self, obs: torch.Tensor) -> torch.Tensor:
    """The actor as nn.Sequential computes it (ReLU modules, not in place)."""
    return torch.tanh(self.net(obs))


def _module_form_critics(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
    """EnsembleCritics through its layer modules, ReLU not in place."""
    x = torch.cat([obs, act], dim=-1).unsqueeze(0).expand(self.n, -1, -1)
    for i, layer in enumerate(self.layers):
        x = layer(x)
        if i < len(self.layers) - 1:
            x = torch.nn.functional.relu(x)
    return x.squeeze(-1)


def _module_form_q1(self, obs: torch.Tensor, act: torch.Tensor, detach_params: bool = False) -> torch.Tensor:
    x = torch.cat([obs, act], dim=-1)
    for i, layer in enumerate(self.layers):
        w, b = layer.weight[0], layer.bias[0]
        if detach_params:
            w, b = w.detach(), b.detach()
        x = torch.addmm(b, x, w)
        if i < len(self.layers) - 1:
            x = torch.nn.functional.relu(x)
    return x.squeeze(-1)


@pytest.mark.parametrize("name", ["td3", "ddpg"])
@pytest.mark.parametrize("threads", [1, 2])
def test_direct_forwards_compute_the_module_form_update_bit_for_bit(name: str, threads: int, monkeypatch):
    """The kernel-direct forwards with in-place ReLU (erci/agents/networks.py), the
    hand-derived backward and LeanAdam's direct zero_grad give the same updates, actions and
    parameters as the module form through autograd and Optimizer.zero_grad, bit for bit, at
    1 and 2 threads."""
    from erci.agents import networks
    from erci.agents.optim import LeanAdam

    def run(module_form: bool) -> tuple[list[np.ndarray], list[torch.Tensor]]:
        with monkeypatch.context() as m:
            if module_form:
                m.setattr(networks.Actor, "forward", _module_form_actor)
                m.setattr(networks.EnsembleCritics, "forward", _module_form_critics)
                m.setattr(networks.EnsembleCritics, "q1", _module_form_q1)
                # and the optimizer's own zero_grad instead of LeanAdam's direct one
                m.setattr(LeanAdam, "zero_grad",
                          lambda self, set_to_none=True: self.opt.zero_grad(set_to_none=set_to_none))
            torch.manual_seed(0)
            agent = TD3Agent(11, 3, AlgoConfig(name=name), torch.device("cpu"))
            # the module form through autograd, the fast form with its hand-derived backward
            agent.manual_backward = not module_form
            out = []
            for step in range(6):
                batch = _batch(11, 3, seed=step)
                torch.manual_seed(100 + step)
                info = agent.update(batch)
                out += [info.td_abs, np.float64(info.critic_loss), agent.act(batch.obs[0].numpy())]
            return out, _all_params(agent)

    with torch_threads(threads):
        _assert_bit_identical(run(module_form=True), run(module_form=False))


def test_lean_adam_zero_grad_clears_the_grads():
    from erci.agents.optim import LeanAdam

    lin = torch.nn.Linear(3, 2)
    opt = LeanAdam(lin.parameters(), lr=1e-3)
    lin(torch.randn(4, 3)).sum().backward()
    assert all(p.grad is not None for p in lin.parameters())
    opt.zero_grad()
    assert all(p.grad is None for p in lin.parameters())
    lin(torch.randn(4, 3)).sum().backward()
    opt.zero_grad(set_to_none=False)
    assert all(p.grad is not None and not p.grad.any() for p in lin.parameters())


def _subnormal_count(tensors: list[torch.Tensor]) -> int:
    tiny = torch.finfo(torch.float32).tiny
    return int(sum(((t != 0) & (t.abs() < tiny)).sum() for t in tensors))


def _bits(t: torch.Tensor) -> torch.Tensor:
    """The float32 bit patterns (torch.equal alone would take -0.0 for 0.0)."""
    return t.detach().contiguous().view(torch.int32)


@pytest.fixture
def one_thread():
    """One torch thread: a thousand tiny steps at two threads spend their time in OpenMP's
    hand-offs (minutes on a busy machine instead of about a second)."""
    with torch_threads(1):
        yield


def test_lean_adam_zeroes_subnormal_moments_and_leaves_parameters_bit_identical(one_thread):
    """Units whose gradient is exactly zero (dead ReLUs) drive Adam's first moment into the
    subnormal range, where it stays; LeanAdam zeroes those moments every FLUSH_EVERY steps.
    The parameters must come out bit for bit as torch's Adam computes them, and a run that
    goes through checkpoint round trips (one between flushes, one whose first step after
    loading is a flush step) must flush on the same steps as an uninterrupted one."""
    from erci.agents.networks import EnsembleCritics
    from erci.agents.optim import FLUSH_EVERY, LeanAdam

    torch.manual_seed(0)
    nets = [EnsembleCritics(5, 2, [16, 16], 2) for _ in range(3)]
    for n in nets[1:]:
        n.load_state_dict(nets[0].state_dict())
    ref = torch.optim.Adam(nets[0].parameters(), lr=3e-4, fused=True)
    lean, resumed = LeanAdam(nets[1].parameters(), lr=3e-4), LeanAdam(nets[2].parameters(), lr=3e-4)
    # entry j of every tensor gets no gradient from step 30 + 100 * (j % 10) on, so moments
    # keep entering the subnormal range (~760 steps after their unit dies) all along
    death = [30 + 100 * (torch.arange(p.numel()) % 10) for p in nets[0].parameters()]
    g = torch.Generator().manual_seed(1)
    n_steps, round_trips = 12 * FLUSH_EVERY + 37, {7 * FLUSH_EVERY + 50, 9 * FLUSH_EVERY - 1}
    before_flush = []
    for step in range(n_steps):  # after this iteration the optimizers have made step + 1 steps
        grads = [torch.randn(p.shape, generator=g) * 1e-3 for p in nets[0].parameters()]
        for gr, d in zip(grads, death, strict=True):
            gr.view(-1)[d <= step] = 0.0
        for net in nets:
            for p, gr in zip(net.parameters(), grads, strict=True):
                p.grad = gr.clone()
        ref.step()
        lean.step()
        resumed.step()
        if step + 1 in round_trips:
            state = resumed.state_dict()
            resumed = LeanAdam(nets[2].parameters(), lr=3e-4)
            resumed.load_state_dict(state)
        if (step + 2) % FLUSH_EVERY == 0:  # the next step flushes: what is there to flush?
            before_flush.append(_subnormal_count([s[k] for s in lean.opt.state.values()
                                                  for k in ("exp_avg", "exp_avg_sq")]))
        if step + 1 >= min(round_trips):
            for a, b in zip(lean.opt.state.values(), resumed.opt.state.values(), strict=True):
                for k in ("exp_avg", "exp_avg_sq"):
                    assert torch.equal(_bits(a[k]), _bits(b[k])), (step, k)
    for pa, pb, pc in zip(*(n.parameters() for n in nets), strict=True):
        assert torch.equal(_bits(pa), _bits(pb)) and torch.equal(_bits(pa), _bits(pc))
    moments = [[s[k] for s in opt.state.values() for k in ("exp_avg", "exp_avg_sq")]
               for opt in (ref, lean.opt)]
    assert _subnormal_count(moments[0]) > 100  # the case arises: torch's Adam keeps them
    assert _subnormal_count(moments[1]) < _subnormal_count(moments[0]) / 5
    # the flushes had work to do right up to the end (so the round trips test the schedule)
    assert all(c > 0 for c in before_flush[8:]), before_flush


@pytest.mark.parametrize("name", ["td3", "ddpg"])
@pytest.mark.parametrize("threads,batch_size", [(1, 256), (1, 100), (2, 256)])
def test_gradients_without_autograd_are_autograds_bit_for_bit(name: str, threads: int, batch_size: int):
    """The hand-derived backward of both steps (EnsembleCritics.set_grads, q1_action_grad,
    Actor.set_grads and the losses' gradients in TD3Agent.update) gives the autograd update
    bit for bit: critic and actor gradients, losses,
    TD errors and every parameter after several steps, with importance weights that are not
    ones, a batch size that is not a power of two, and dead ReLU units (zero gradients)."""
    def run(manual: bool) -> tuple[list[np.ndarray], list[torch.Tensor]]:
        torch.manual_seed(0)
        agent = TD3Agent(11, 3, AlgoConfig(name=name, hidden_sizes=[64, 48]), torch.device("cpu"))
        agent.manual_backward = manual
        with torch.no_grad():  # some units dead for every input: exactly zero gradients
            agent.critics.layers[0].bias[:, :, :8] = -100.0
        out = []
        for step in range(5):
            batch = _batch(11, 3, n=batch_size, seed=step)
            torch.manual_seed(100 + step)
            info = agent.update(batch)
            out += [info.td_abs, np.float64(info.critic_loss)]
            out += [p.grad.numpy().copy() for p in agent.critics.parameters()]
            if info.actor_loss is not None:
                out += [np.float64(info.actor_loss)] + [p.grad.numpy().copy() for p in agent.actor.parameters()]
        return out, _all_params(agent)

    with torch_threads(threads):
        ref, new = run(manual=False), run(manual=True)
    assert any((g == 0).any() for g in new[0] if g.ndim == 3)
    _assert_bit_identical(ref, new)


def test_the_fast_path_is_a_config_key_and_refuses_what_it_cannot_compute():
    from erci.agents.networks import Actor, linear_layers
    from erci.config import ConfigError
    from tests.conftest import smoke_cfg

    assert smoke_cfg().algo.manual_backward is True
    with pytest.raises(ConfigError, match=r"algo\.manual_backward"):
        smoke_cfg("algo.batched_critics=false")
    textbook = smoke_cfg("algo.batched_critics=false", "algo.manual_backward=false").algo
    assert TD3Agent(3, 1, textbook, torch.device("cpu")).manual_backward is False
    with pytest.raises(ValueError, match="algo.manual_backward needs algo.batched_critics"):
        TD3Agent(3, 1, dataclasses.replace(textbook, manual_backward=True), torch.device("cpu"))
    # a layer the forwards would skip is refused, naming it
    actor = Actor(3, 1, [8])
    assert len(linear_layers(actor.net)) == 2
    net = torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.LayerNorm(8), torch.nn.Linear(8, 1))
    with pytest.raises(TypeError, match="layer 1 is LayerNorm"):
        linear_layers(net)
