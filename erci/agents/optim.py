"""Adam with the per-call Python set-up of ``torch.optim.Adam.step`` taken out.

``Adam(fused=True).step`` gathers its state lists, checks for graph capture and groups the
tensors by device on every call; on CPU that costs about as much as the fused kernel
itself for TD3's critics (~0.17 ms each, 1.5 calls per update). ``LeanAdam`` keeps a
``torch.optim.Adam(fused=True)`` as the owner of the hyper-parameters and state (so
checkpoints are the optimizer's own ``state_dict``) and, once the state exists, calls the
kernel that ``Adam.step`` ends in (``torch._fused_adam_``) with lists gathered once.
``tests/test_fast_update.py`` checks it against ``Adam.step`` bit for bit.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import nn


class LeanAdam:
    """Adam (no amsgrad, no weight decay) over one device's float parameters."""

    def __init__(self, params: Iterable[nn.Parameter], lr: float) -> None:
        self.opt = torch.optim.Adam(params, lr=lr, fused=True)
        self._state: tuple[list[torch.Tensor], list[torch.Tensor], list[torch.Tensor]] | None = None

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
            return
        exp_avgs, exp_avg_sqs, steps = self._state
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False, lr=group["lr"],
                           beta1=beta1, beta2=beta2, weight_decay=group["weight_decay"], eps=group["eps"],
                           maximize=False, grad_scale=None, found_inf=None)

    def _gather(self, params: list[torch.Tensor]) -> tuple[list[torch.Tensor], list[torch.Tensor], list[torch.Tensor]]:
        """The optimizer's state tensors, in parameter order."""
        state = [self.opt.state[p] for p in params]
        return [s["exp_avg"] for s in state], [s["exp_avg_sq"] for s in state], [s["step"] for s in state]

    def state_dict(self) -> dict:
        return self.opt.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.opt.load_state_dict(state)
        self._state = None  # the state tensors were replaced
