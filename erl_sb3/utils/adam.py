"""Adam on one flat tensor: the fused kernel called directly, and an optimizer's per-parameter
state gathered into flat tensors and split back.

The written-out learner steps (:mod:`erl_sb3.dqn.td`, :mod:`erl_sb3.td3.fused`) train a flat
copy of a module's parameters and hand the result back to the module and its optimizer, so that
saving, loading and the EA see the usual per-parameter tensors. On tensors this small,
``Optimizer.step``'s bookkeeping costs several times the kernel, so they call the kernel itself.
"""

from __future__ import annotations

import functools
from typing import Any

import torch


@functools.cache
def fused_adam_available(device: torch.device) -> bool:
    """Whether this torch has Adam's fused kernel on ``device`` (on CPU: torch 2.4 and later)."""
    try:
        torch.optim.Adam([torch.zeros(1, device=device, requires_grad=True)], fused=True)
    except (RuntimeError, ValueError):
        return False
    return True


def init_adam_state(leaf: torch.Tensor, amsgrad: bool) -> dict[str, torch.Tensor]:
    """Adam's state for ``leaf``, made as Adam makes it on its first step (the fused kernel wants
    its step count on the parameters' device, as Adam puts it)."""
    state = {
        "step": torch.zeros((), dtype=torch.float32, device=leaf.device),
        "exp_avg": torch.zeros_like(leaf, memory_format=torch.preserve_format),
        "exp_avg_sq": torch.zeros_like(leaf, memory_format=torch.preserve_format),
    }
    if amsgrad:
        state["max_exp_avg_sq"] = torch.zeros_like(leaf, memory_format=torch.preserve_format)
    return state


def fused_adam_step(
    leaf: torch.Tensor, grad: torch.Tensor, state: dict[str, torch.Tensor], group: dict
) -> None:
    """``torch.optim.Adam(fused=True).step()`` on ``leaf`` (a tensor without autograd) with its
    gradient ``grad``, the settings of the param group ``group`` and the state ``state``
    (filled on the first step as :func:`init_adam_state` makes it): the step count advanced,
    then the kernel Adam itself calls."""
    if not state:
        state.update(init_adam_state(leaf, group["amsgrad"]))
    state["step"].add_(1)
    beta1, beta2 = group["betas"]
    torch._fused_adam_(
        [leaf], [grad], [state["exp_avg"]], [state["exp_avg_sq"]],
        [state["max_exp_avg_sq"]] if group["amsgrad"] else [], [state["step"]],
        lr=group["lr"], beta1=beta1, beta2=beta2, weight_decay=group["weight_decay"],
        eps=group["eps"], amsgrad=group["amsgrad"], maximize=group["maximize"],
    )  # fmt: skip


def flat_adam_state(optimizer: torch.optim.Optimizer, params: list[torch.Tensor]) -> dict[str, torch.Tensor]:
    """``optimizer``'s state over ``params`` as one flat state: each per-entry value (exp_avg,
    say) concatenated in order, the step count as the first parameter's. Empty before its first
    step."""
    states = [optimizer.state.get(p, {}) for p in params]
    if not states[0]:
        return {}
    return {
        key: torch.cat([s[key].reshape(-1) for s in states])
        if value.shape == params[0].shape
        else value.clone()
        for key, value in states[0].items()
    }


def set_flat_adam_state(
    optimizer: torch.optim.Optimizer, params: list[torch.Tensor], state: dict[str, Any]
) -> None:
    """Split a flat state over ``params`` (as :func:`flat_adam_state` gives it) back into
    ``optimizer``'s per-parameter state."""
    total, offset = sum(p.numel() for p in params), 0
    for p in params:
        optimizer.state[p] = {
            key: value[offset : offset + p.numel()].view_as(p).clone()
            if value.dim() == 1 and value.numel() == total
            else value.clone()
            for key, value in state.items()
        }
        offset += p.numel()
