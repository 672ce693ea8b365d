"""The fused TD step of :meth:`MultiHeadDQN.train`: a train call's steps on the learner's trainable
parameters held as one flat leaf.

Per step the target network on s' (with the online one beside it, for double-DQN targets) runs as
one population without gradients, and the online network on s as one with them, both through
:class:`~erl_sb3.dqn.stacked.StackedQ`; the optimizer
steps one tensor; the Polyak update is two in-place ops on the flat target vector; no value is read
back to the host. The batches of all steps are drawn up front
(:meth:`~erl_sb3.dqn.buffers.MultiAgentReplayBuffer.sample_steps`, the rows ``sample`` would draw).
The parameters, the optimizer's state and the target network are written back to the modules at
the end, so saving, loading and the EA see the usual per-parameter tensors. Elementwise this is
the per-parameter step; only sums (the batched products, the gradient norm) may round differently.
"""

from __future__ import annotations

from typing import Any, Protocol

import torch
from torch.nn.utils import clip_grad_norm_, parameters_to_vector

from erl_sb3.dqn.buffers import MultiAgentReplayBufferSamples
from erl_sb3.dqn.stacked import StackedQ


class TDLearner(Protocol):
    """What the fused step uses of :class:`~erl_sb3.dqn.multihead_dqn.MultiHeadDQN` (a Protocol,
    so that this module need not import the class that imports it)."""

    policy: Any
    q_net: torch.nn.Module
    q_net_target: torch.nn.Module
    replay_buffer: Any
    double_q: bool
    max_grad_norm: float
    tau: float
    target_update_interval: int
    _n_updates: int
    _vec_normalize_env: Any

    def td_target_values(
        self, data: Any, next_target: torch.Tensor, next_online: torch.Tensor | None
    ) -> torch.Tensor: ...

    def td_losses(self, q: torch.Tensor, target: torch.Tensor, data: Any) -> torch.Tensor: ...


#: Steps whose batches are drawn and converted at once (bounds the memory: 256 batches of 256).
CHUNK = 256


class FlatTD:
    """``model``'s trainable parameters (its optimizer's, the Q-network's last ones: the heads, or
    every parameter with ``train_trunk``) as one leaf, with the optimizer's state and the target
    network flattened beside it, for one :meth:`MultiHeadDQN.train` call."""

    def __init__(self, model: TDLearner) -> None:
        self.model = model
        optimizer = model.policy.optimizer
        params = list(model.q_net.parameters())
        self.trainable = [p for group in optimizer.param_groups for p in group["params"]]
        if len(optimizer.param_groups) != 1 or [
            id(p) for p in params[len(params) - len(self.trainable) :]
        ] != [id(p) for p in self.trainable]:
            raise ValueError(
                "MultiHeadDQN.train needs one optimizer group over the Q-network's last parameters"
            )
        self.stacked = StackedQ(model.q_net)
        # Everything in the stacked layout (the trunk first there too), so a step only views it.
        layout = self.stacked.layout
        full = self.stacked.to_layout(parameters_to_vector(params).detach()[None])[0]
        self.offset = len(full) - sum(p.numel() for p in self.trainable)
        self.tail = layout[self.offset :] - self.offset  # layout position -> entry of the trainable tail
        self.frozen = full[: self.offset]
        self.leaf = full[self.offset :].clone().requires_grad_(True)
        self.target = self.stacked.to_layout(
            parameters_to_vector(model.q_net_target.parameters()).detach()[None]
        )[0]
        hyper = {k: v for k, v in optimizer.param_groups[0].items() if k != "params"}
        if (
            isinstance(optimizer, torch.optim.Adam | torch.optim.AdamW)
            and hyper.get("fused") is None
            and not hyper.get("foreach")
        ):
            hyper["fused"] = True  # unless chosen: one kernel, the same arithmetic as the per-parameter loop
        self.optimizer = type(optimizer)([self.leaf], **hyper)
        states = [optimizer.state.get(p, {}) for p in self.trainable]
        if states[0]:
            self.optimizer.state[self.leaf] = {
                key: torch.cat([s[key].reshape(-1) for s in states])[self.tail]
                if _per_entry(states[0][key], self.trainable[0]) else states[0][key].clone()
                for key in states[0]
            }  # fmt: skip

    def theta(self) -> torch.Tensor:
        """The whole online parameter vector (D,), the trainable part the leaf."""
        return torch.cat([self.frozen, self.leaf]) if self.offset else self.leaf

    def step(self, data: MultiAgentReplayBufferSamples) -> torch.Tensor:
        """One TD update on the batch ``data``; returns its loss (a tensor: nothing is synced)."""
        model, theta, stacked = self.model, self.theta(), self.stacked
        with torch.no_grad():  # the target network on s' and, for double-DQN, the online one too
            nets = [theta.detach(), self.target] if model.double_q else [self.target]
            q_next = stacked.q_values(
                stacked.from_layout(torch.stack(nets)), data.next_observations.expand(len(nets), -1, -1)
            )
            target = model.td_target_values(data, q_next[-1], q_next[0] if model.double_q else None)
        q = stacked.q_values(stacked.from_layout(theta[None]), data.observations[None])[0]
        loss = model.td_losses(q, target, data).sum()
        self.leaf.grad = None  # what zero_grad() does, without its overhead
        loss.backward()
        clip_grad_norm_([self.leaf], model.max_grad_norm)
        self.optimizer.step()
        model._n_updates += 1
        if model._n_updates % model.target_update_interval == 0:
            with torch.no_grad():  # as SB3's polyak_update: target * (1 - tau) + tau * online
                self.target.mul_(1 - model.tau).add_(self.theta().detach(), alpha=model.tau)
        return loss.detach()

    def write_back(self) -> None:
        """The trained parameters, the optimizer's state and the target network into the modules."""
        with torch.no_grad():
            copy_into(self.trainable, self._from_tail(self.leaf.detach()))
            flat_target = torch.empty_like(self.target)
            flat_target[self.stacked.layout] = self.target
            copy_into(list(self.model.q_net_target.parameters()), flat_target)
        state = self.optimizer.state.get(self.leaf, {})
        per_entry = {k: self._from_tail(v) for k, v in state.items() if _per_entry(v, self.leaf)}
        offset = 0
        for p in self.trainable:
            self.model.policy.optimizer.state[p] = {
                key: value[offset : offset + p.numel()].view_as(p).clone()
                if key in per_entry
                else value.clone()
                for key, value in {**state, **per_entry}.items()
            }
            offset += p.numel()

    def _from_tail(self, values: torch.Tensor) -> torch.Tensor:
        """Trainable entries in layout order -> in parameter order."""
        out = torch.empty_like(values)
        out[self.tail] = values
        return out


def train_steps(model: TDLearner, gradient_steps: int, batch_size: int) -> list[torch.Tensor]:
    """``gradient_steps`` fused TD steps on ``model``'s replay buffer; their losses."""
    td, losses = FlatTD(model), []
    for start in range(0, gradient_steps, CHUNK):
        steps = min(CHUNK, gradient_steps - start)
        batches = model.replay_buffer.sample_steps(steps, batch_size, env=model._vec_normalize_env)
        losses += [td.step(MultiAgentReplayBufferSamples(*(x[i] for x in batches))) for i in range(steps)]
    td.write_back()
    return losses


def _per_entry(value: Any, like: torch.Tensor) -> bool:
    """Whether an optimizer state value holds one entry per parameter entry (exp_avg, say), not a
    scalar (step)."""
    return isinstance(value, torch.Tensor) and value.shape == like.shape


def copy_into(params: list[torch.Tensor], flat: torch.Tensor) -> None:
    """Copy the flat vector ``flat`` into ``params``, in order (not torch's ``vector_to_parameters``,
    which makes the parameters views of the caller's tensor)."""
    for p, chunk in zip(params, flat.split([p.numel() for p in params]), strict=True):
        p.copy_(chunk.view_as(p))
