"""Adam with the per-call Python set-up of ``torch.optim.Adam.step`` taken out.

``Adam(fused=True).step`` gathers its state lists, checks for graph capture and groups the
tensors by device on every call; on CPU that costs about as much as the fused kernel
itself for TD3's critics (~0.17 ms each, 1.5 calls per update). ``LeanAdam`` keeps a
``torch.optim.Adam(fused=True)`` as the owner of the hyper-parameters and state (so
checkpoints are the optimizer's own ``state_dict``) and, once the state exists, calls the
kernel that ``Adam.step`` ends in (``torch._fused_adam_``) with lists gathered once.
``tests/test_fast_update.py`` checks it against ``Adam.step`` bit for bit.

It also zeroes *subnormal* moments every ``FLUSH_EVERY`` steps. A parameter whose gradient
is exactly zero (a dead ReLU unit's weights, common in TD3's networks) has its first moment
multiplied by beta1 = 0.9 every step; it falls into the subnormal range (below 1.2e-38)
after several hundred steps and then stays there for good, because 0.9 times the smallest
subnormal rounds back to it. x86 CPUs handle subnormal operands in microcode, so the Adam
kernel slows down severalfold once a few percent of the moments are subnormal (measured:
0.68 ms instead of 0.15 ms per critic step after 6000 Reacher steps; docs/benchmarks.md).
Zeroing them is a float-level difference confined to values that cannot move a parameter:
the step they contribute, lr * m / (sqrt(v) + eps), is below 1e-30, far under the last bit
of any parameter of an initialised network, so the parameters stay bit for bit the same
(``tests/test_fast_update.py`` checks this over a long run with dead units). This is done
here rather than with the CPU's flush-to-zero mode (``torch.set_flush_denormal``) because
that mode is per thread (torch's worker threads would keep the slow path) and would also
change the arithmetic of everything else on the thread, the environment included.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import nn

# How often the subnormal moments are zeroed: a moment decaying through the subnormal range
# takes ~150 steps to cross it, so at most this many steps of slow arithmetic per element.
FLUSH_EVERY = 100
_TINY = torch.finfo(torch.float32).tiny


class LeanAdam:
    """Adam (no amsgrad, no weight decay) over one device's float parameters."""

    def __init__(self, params: Iterable[nn.Parameter], lr: float) -> None:
        self.opt = torch.optim.Adam(params, lr=lr, fused=True)
        self._state: tuple[list[torch.Tensor], list[torch.Tensor], list[torch.Tensor]] | None = None
        self._n_steps = 0  # the optimizer's step count, for the flush schedule (read from its state)
        self._ones: list[torch.Tensor] = []

    def zero_grad(self, set_to_none: bool = True) -> None:
        if not set_to_none:
            self.opt.zero_grad(set_to_none=False)
            return
        # what Optimizer.zero_grad(set_to_none=True) does, without its per-call profiler
        # hooks (it has no other effect on parameters without a grad hook)
        for p in self.opt.param_groups[0]["params"]:
            p.grad = None

    def step(self) -> None:
        group = self.opt.param_groups[0]
        params = group["params"]
        grads = [p.grad for p in params]
        missing = any(g is None for g in grads)
        if self._state is None or missing:
            self.opt.step()  # the first step creates the state; Adam skips params without grads
            self._state = None if missing else self._gather(params)
        else:
            exp_avgs, exp_avg_sqs, steps = self._state
            beta1, beta2 = group["betas"]
            # adding a list of one-tensors skips the per-tensor wrap of a Python scalar
            # (half the cost of this call at TD3's sizes); the sum is the same float
            torch._foreach_add_(steps, self._ones)
            torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False, lr=group["lr"],
                               beta1=beta1, beta2=beta2, weight_decay=group["weight_decay"], eps=group["eps"],
                               maximize=False, grad_scale=None, found_inf=None)
            self._n_steps += 1
        # the schedule follows the optimizer's own step count (also through the first step
        # after a checkpoint is loaded), so a resumed run flushes on the same steps as an
        # uninterrupted one
        if self._state is not None and self._n_steps % FLUSH_EVERY == 0:
            flush_subnormals(self._state[0] + self._state[1])

    def _gather(self, params: list[torch.Tensor]) -> tuple[list[torch.Tensor], list[torch.Tensor], list[torch.Tensor]]:
        """The optimizer's state tensors, in parameter order."""
        state = [self.opt.state[p] for p in params]
        self._n_steps = int(state[0]["step"]) if state else 0
        self._ones = [torch.ones_like(state[0]["step"])] * len(state) if state else []
        return [s["exp_avg"] for s in state], [s["exp_avg_sq"] for s in state], [s["step"] for s in state]

    def state_dict(self) -> dict:
        return self.opt.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.opt.load_state_dict(state)
        self._state = None  # the state tensors were replaced


def flush_subnormals(tensors: list[torch.Tensor]) -> None:
    """Set the subnormal entries of float32 ``tensors`` to zero, in place (see the module
    docstring: they cost microcode assists on every later operation and carry no value)."""
    for t in tensors:
        t.masked_fill_(t.abs() < _TINY, 0.0)
