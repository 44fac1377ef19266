"""Actor and critic MLPs shared by DDPG and TD3.

Two critic implementations compute the same function: ``CriticList`` (``n`` separate
MLPs, the textbook form) and ``EnsembleCritics`` (the ``n`` critics' layers stacked into
one batched matmul per layer, ``torch.baddbmm``), which is faster on small networks
because it issues one kernel per layer instead of ``n``. ``algo.batched_critics`` picks
one; a test checks that one update of both gives the same result to float tolerance.

The forward passes call the kernels directly (no ``nn.Module`` call per layer) and apply
ReLU in place on the fresh layer output: neither changes a bit of the result (the linear
layers' backward needs their inputs, not their outputs, and ReLU's backward mask is the
same read from its output), and they save the module dispatch and one allocation of an
activation per layer, which at one thread is a measurable part of a TD3 step
(``tests/test_fast_update.py`` checks both against the module form bit for bit).

The actor and the stacked critics also have their backward written out
(``*_keeping_inputs`` forwards, ``set_grads``, ``q1_action_grad``): the operations
PyTorch's derivative formulas run for these forwards, in the same order, without the
autograd engine's graph and buffers. ``TD3Agent.update`` uses them with the stacked
critics; a test checks every gradient and parameter against autograd bit for bit.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def mlp(in_dim: int, hidden: list[int], out_dim: int) -> nn.Sequential:
    """Linear -> ReLU -> ... -> Linear: the only layer pattern the forwards below and the
    hand-derived backward compute (``linear_layers`` refuses any other)."""
    layers: list[nn.Module] = []
    last = in_dim
    for h in hidden:
        layers += [nn.Linear(last, h), nn.ReLU()]
        last = h
    layers.append(nn.Linear(last, out_dim))
    return nn.Sequential(*layers)


def linear_layers(net: nn.Sequential) -> list[nn.Linear]:
    """The Linear layers of a Linear -> ReLU -> ... -> Linear network, in order.

    The forwards run these layers with ReLU between them and never call the modules, so a
    network holding anything else (a LayerNorm, a Dropout, another activation) would have
    that layer silently skipped: it is refused instead, naming the layer."""
    mods = list(net)
    for k, m in enumerate(mods):
        want = nn.Linear if k % 2 == 0 else nn.ReLU
        if type(m) is not want:
            raise TypeError(f"layer {k} is {type(m).__name__}: the actor and critics compute only "
                            "Linear -> ReLU -> ... -> Linear (their forwards and the hand-derived backward "
                            "would skip it); extend erci/agents/networks.py's forwards and set_grads first")
    if not mods or len(mods) % 2 == 0:
        raise TypeError("the network must end with a Linear layer")
    return [m for m in mods if isinstance(m, nn.Linear)]


def relu_chain(x: torch.Tensor, layers: list, apply, inputs: list[torch.Tensor] | None = None) -> torch.Tensor:
    """The one layer loop: ``apply(layer, x)`` for each layer with an in-place ReLU after
    every layer but the last; with ``inputs``, each layer's input is appended to it (what
    the hand-derived backward needs)."""
    last = len(layers) - 1
    for i, layer in enumerate(layers):
        if inputs is not None:
            inputs.append(x)
        x = apply(layer, x)
        if i < last:
            x = x.relu_()
    return x


def _linear(lin: nn.Linear, x: torch.Tensor) -> torch.Tensor:
    return F.linear(x, lin.weight, lin.bias)


def _linear_detached(lin: nn.Linear, x: torch.Tensor) -> torch.Tensor:
    return F.linear(x, lin.weight.detach(), lin.bias.detach())


def _stacked(layer: EnsembleLinear, x: torch.Tensor) -> torch.Tensor:
    return torch.baddbmm(layer.bias, x, layer.weight)


def _first_member(layer: EnsembleLinear, x: torch.Tensor) -> torch.Tensor:
    return torch.addmm(layer.bias[0], x, layer.weight[0])


def _first_member_detached(layer: EnsembleLinear, x: torch.Tensor) -> torch.Tensor:
    return torch.addmm(layer.bias[0].detach(), x, layer.weight[0].detach())


class Actor(nn.Module):
    """Deterministic policy a = tanh(MLP(s)) in [-1, 1]^d (envs rescale to their bounds)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int]) -> None:
        super().__init__()
        self.net = mlp(obs_dim, hidden, act_dim)
        # a plain list (the modules stay registered in self.net; deepcopy copies it along)
        self._linears = linear_layers(self.net)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(relu_chain(obs, self._linears, _linear))

    @torch.no_grad()
    def forward_keeping_inputs(self, obs: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """``forward`` without autograd, returning also each layer's input, for ``set_grads``."""
        inputs: list[torch.Tensor] = []
        return torch.tanh(relu_chain(obs, self._linears, _linear, inputs)), inputs

    @torch.no_grad()
    def set_grads(self, grad_action: torch.Tensor, action: torch.Tensor, inputs: list[torch.Tensor]) -> None:
        """Set every weight's and bias's ``.grad`` from d loss / d action, given the action and
        the layer inputs of ``forward_keeping_inputs``: autograd's operations for ``forward``
        in its order (tanh's backward from its output; ``F.linear`` is ``addmm(b, x, W.T)``,
        whose weight gradient autograd forms as grad.T @ x because W.T is column-major), so
        the same bits (``tests/test_fast_update.py``)."""
        g = torch.ops.aten.tanh_backward(grad_action, action)
        for i in range(len(self._linears) - 1, -1, -1):
            lin, x = self._linears[i], inputs[i]
            lin.weight.grad = g.t().mm(x)
            lin.bias.grad = g.sum(0)
            if i > 0:
                g = torch.ops.aten.threshold_backward(g.mm(lin.weight), x, 0)


class CriticList(nn.Module):
    """``n`` independent Q(s, a) networks; forward returns a tensor of shape (n, batch)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int], n: int) -> None:
        super().__init__()
        self.qs = nn.ModuleList(mlp(obs_dim + act_dim, hidden, 1) for _ in range(n))
        self._linears = [linear_layers(q) for q in self.qs]

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, act], dim=-1)
        return torch.stack([relu_chain(x, layers, _linear).squeeze(-1) for layers in self._linears])

    def q1(self, obs: torch.Tensor, act: torch.Tensor, detach_params: bool = False) -> torch.Tensor:
        """The first critic alone: the one the actor ascends (Fujimoto et al. 2018).
        ``detach_params``: gradients flow to the inputs only (the actor step needs no
        critic weight gradients)."""
        x = torch.cat([obs, act], dim=-1)
        return relu_chain(x, self._linears[0], _linear_detached if detach_params else _linear).squeeze(-1)

    def stacked_state(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Per layer: weights (n, in, out) and biases (n, 1, out), for EnsembleCritics."""
        layers = self._linears
        return [(torch.stack([ls[k].weight.detach().T for ls in layers]),
                 torch.stack([ls[k].bias.detach()[None, :] for ls in layers])) for k in range(len(layers[0]))]


class EnsembleLinear(nn.Module):
    """``n`` linear layers applied to ``n`` inputs at once: y_i = x_i W_i + b_i."""

    def __init__(self, n: int, in_features: int, out_features: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(n, 1, out_features))
        # nn.Linear's default initialisation, member by member: U(-1/sqrt(in), 1/sqrt(in)).
        bound = 1.0 / math.sqrt(in_features)
        with torch.no_grad():
            for i in range(n):
                w = torch.empty(out_features, in_features)
                nn.init.kaiming_uniform_(w, a=math.sqrt(5))
                self.weight[i].copy_(w.T)
                self.bias[i].uniform_(-bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class EnsembleCritics(nn.Module):
    """The ``n`` critics as one stacked network; same interface as CriticList."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int], n: int) -> None:
        super().__init__()
        sizes = [obs_dim + act_dim, *hidden, 1]
        self.n = n
        self.layers = nn.ModuleList(EnsembleLinear(n, a, b) for a, b in zip(sizes, sizes[1:], strict=False))

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, act], dim=-1).unsqueeze(0).expand(self.n, -1, -1)
        return relu_chain(x, self.layers, _stacked).squeeze(-1)

    @torch.no_grad()
    def forward_keeping_inputs(self, obs: torch.Tensor, act: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """``forward`` without autograd, returning also each layer's input, for
        ``set_grads``: the critic step's backward without the autograd engine."""
        x = torch.cat([obs, act], dim=-1).unsqueeze(0).expand(self.n, -1, -1)
        inputs: list[torch.Tensor] = []
        return relu_chain(x, self.layers, _stacked, inputs).squeeze(-1), inputs

    @torch.no_grad()
    def set_grads(self, grad_q: torch.Tensor, inputs: list[torch.Tensor]) -> None:
        """Set every weight's and bias's ``.grad`` to d loss / d parameter, given d loss / d q
        (shape (n, batch)) and the layer inputs of ``forward_keeping_inputs``.

        Each gradient is computed by the operations autograd runs for ``forward`` (PyTorch's
        derivative formulas for baddbmm and in-place ReLU, the bias's broadcast summed over the
        batch), in the same order, so the results are the same bits
        (``tests/test_fast_update.py``); what is saved is the autograd engine's own work (its
        graph, nodes and gradient buffers), about 0.15 ms of a 2 ms critic step at one thread."""
        g = grad_q.unsqueeze(-1)
        for i in range(len(self.layers) - 1, -1, -1):
            layer, x = self.layers[i], inputs[i]
            layer.weight.grad = torch.bmm(x.transpose(1, 2), g)
            layer.bias.grad = g.sum(1, keepdim=True)
            if i > 0:
                # x is the previous layer's in-place ReLU output: its mask is x > 0
                g = torch.ops.aten.threshold_backward(torch.bmm(g, layer.weight.transpose(1, 2)), x, 0)

    @torch.no_grad()
    def q1_keeping_inputs(self, obs: torch.Tensor, act: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """``q1`` without autograd, returning also each layer's input, for ``q1_action_grad``."""
        inputs: list[torch.Tensor] = []
        return relu_chain(torch.cat([obs, act], dim=-1), self.layers, _first_member, inputs).squeeze(-1), inputs

    @torch.no_grad()
    def q1_action_grad(self, grad_q: torch.Tensor, inputs: list[torch.Tensor], act_dim: int) -> torch.Tensor:
        """d loss / d action through the first critic, given d loss / d q1 and the inputs of
        ``q1_keeping_inputs``; the critic's own gradients are not formed (the actor step
        does not need them), as with ``q1(..., detach_params=True)``. Autograd's operations
        (addmm's input gradient grad @ W.T, in-place ReLU, the concatenation's slice)."""
        g = grad_q.unsqueeze(-1)
        for i in range(len(self.layers) - 1, -1, -1):
            g = g.mm(self.layers[i].weight[0].t())
            if i > 0:
                g = torch.ops.aten.threshold_backward(g, inputs[i], 0)
        return g[:, g.shape[1] - act_dim:]

    def q1(self, obs: torch.Tensor, act: torch.Tensor, detach_params: bool = False) -> torch.Tensor:
        return relu_chain(torch.cat([obs, act], dim=-1), self.layers,
                          _first_member_detached if detach_params else _first_member).squeeze(-1)

    @torch.no_grad()
    def load_stacked(self, stacked: list[tuple[torch.Tensor, torch.Tensor]]) -> None:
        for layer, (w, b) in zip(self.layers, stacked, strict=True):
            layer.weight.copy_(w)
            layer.bias.copy_(b)

