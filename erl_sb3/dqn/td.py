"""The fused TD step of :meth:`MultiHeadDQN.train`, for one critic or a stack of them: a train
call's steps on K critics' trainable parameters held as one (K, D_trainable) leaf.

Per step the target networks on s' (with the online ones beside them, for double-DQN targets) run
as one population without gradients, and the online networks on s as one with them, both through
:class:`~erl_sb3.dqn.stacked.StackedQ`; the optimizer steps one tensor; each critic's gradient is
clipped to its own norm; the Polyak update is two in-place ops on the flat targets; no value is
read back to the host. Each critic has its own discount, or learns Monte-Carlo targets: the
stored return of the rest of its episode (:attr:`MultiAgentReplayBufferSamples.returns`), rows
without one left out. The batches of all steps are drawn up front
(:meth:`~erl_sb3.dqn.buffers.MultiAgentReplayBuffer.sample_steps`, the rows ``sample`` would draw).

:class:`FlatTD` is the one-critic case on the modules of a :class:`MultiHeadDQN`: the
parameters, the optimizer's state and the target network are read from them and written back at
the end, so saving, loading and the EA see the usual per-parameter tensors. Elementwise this is
the per-parameter step; only sums (the batched products, the gradient norm) may round differently.
A portfolio (:class:`~erl_sb3.merl.portfolio.PortfolioLearner`) keeps K critics as tensors and
trains them through :class:`StackedTD` at about the cost of one.
"""

from __future__ import annotations

from typing import Any, Protocol

import torch
from torch.nn.utils import parameters_to_vector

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
    gamma: float
    max_grad_norm: float
    tau: float
    target_update_interval: int
    _n_updates: int
    _vec_normalize_env: Any

    def td_target_values(
        self, data: Any, next_target: torch.Tensor, next_online: torch.Tensor | None,
        gamma: float | torch.Tensor | None = None,
    ) -> torch.Tensor: ...  # fmt: skip

    def td_losses(
        self, q: torch.Tensor, target: torch.Tensor, data: Any, mask: torch.Tensor | None = None
    ) -> torch.Tensor: ...


#: Steps whose batches are drawn and converted at once (bounds the memory: 256 batches of 256).
CHUNK = 256


class StackedTD:
    """K critics of ``model``'s Q-network shape, trained together on ``model``'s replay buffer with
    its loss, targets, clipping, Polyak rate and optimizer type and settings.

    :param online: (K, D) the critics' parameter vectors (the order of ``q_net.parameters()``).
    :param target: (K, D) their target networks. The entries that train are those of the
        model's optimizer (:func:`trainable_parameters`: the heads, or all with ``train_trunk``).
    :param gammas: (K,) each critic's discount.
    :param monte_carlo: (K,) which critics learn the stored returns instead of bootstrapped targets.
    :param state: the optimizer's state over the (K, trainable) entries, as :meth:`result` gives
        it (None: a fresh optimizer).
    """

    def __init__(
        self, model: TDLearner, online: torch.Tensor, target: torch.Tensor,
        gammas: torch.Tensor, monte_carlo: torch.Tensor, state: dict[str, torch.Tensor] | None = None,
    ) -> None:  # fmt: skip
        self.model, self.k = model, len(online)
        self.trainable = trainable_parameters(model)
        self.stacked = StackedQ(model.q_net)
        # Everything in the stacked layout (the trunk first there too), so a step only views it.
        layout = self.stacked.layout
        full = self.stacked.to_layout(online.detach())
        self.offset = full.shape[1] - sum(p.numel() for p in self.trainable)
        self.tail = layout[self.offset :] - self.offset  # layout position -> entry of the trainable tail
        self.frozen = full[:, : self.offset]
        self.leaf = full[:, self.offset :].clone().requires_grad_(True)
        self.target = self.stacked.to_layout(target.detach())
        device = self.leaf.device
        self.gammas = gammas.to(device, torch.float32).view(-1, 1, 1)
        self.monte_carlo = monte_carlo.to(device).view(-1, 1, 1)
        self.any_mc = bool(monte_carlo.any())
        optimizer = model.policy.optimizer
        hyper = {k: v for k, v in optimizer.param_groups[0].items() if k != "params"}
        if (
            isinstance(optimizer, torch.optim.Adam | torch.optim.AdamW)
            and hyper.get("fused") is None
            and not hyper.get("foreach")
        ):
            hyper["fused"] = True  # unless chosen: one kernel, the same arithmetic as the per-parameter loop
        self.optimizer = type(optimizer)([self.leaf], **hyper)
        if state:
            self.optimizer.state[self.leaf] = {
                key: value[:, self.tail] if _per_entry(value, self.leaf) else value.clone()
                for key, value in state.items()
            }

    def theta(self) -> torch.Tensor:
        """The critics' whole online vectors (K, D), in layout order, the trainable part the leaf."""
        return torch.cat([self.frozen, self.leaf], 1) if self.offset else self.leaf

    def step(self, data: MultiAgentReplayBufferSamples) -> torch.Tensor:
        """One TD update of every critic on the batch ``data``; returns the loss summed over the
        critics (a tensor: nothing is synced)."""
        model, theta, stacked, k = self.model, self.theta(), self.stacked, self.k
        with torch.no_grad():  # the target networks on s' and, for double-DQN, the online ones too
            nets = torch.cat([theta.detach(), self.target]) if model.double_q else self.target
            q_next = stacked.q_values(
                stacked.from_layout(nets), data.next_observations.expand(len(nets), -1, -1)
            )
            target = model.td_target_values(
                data, q_next[-k:], q_next[:k] if model.double_q else None, self.gammas
            )
            mask = None
            if self.any_mc:  # Monte-Carlo critics: the stored return; rows without one left out
                known = data.returns.isfinite()
                target = torch.where(self.monte_carlo, data.returns.nan_to_num(), target)
                mask = torch.where(self.monte_carlo, known, True)
        q = stacked.q_values(stacked.from_layout(theta), data.observations.expand(k, -1, -1))
        loss = model.td_losses(q, target, data, mask).sum()
        self.leaf.grad = None  # what zero_grad() does, without its overhead
        loss.backward()
        with torch.no_grad():  # clip_grad_norm_'s rule, one norm per critic
            grad = self.leaf.grad
            norm = torch.linalg.vector_norm(grad, dim=1, keepdim=True)
            grad.mul_((model.max_grad_norm / (norm + 1e-6)).clamp(max=1.0))
        self.optimizer.step()
        model._n_updates += 1
        if model._n_updates % model.target_update_interval == 0:
            with torch.no_grad():  # as SB3's polyak_update: target * (1 - tau) + tau * online
                self.target.mul_(1 - model.tau).add_(self.theta().detach(), alpha=model.tau)
        return loss.detach()

    def result(self) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """(online (K, D), target (K, D), optimizer state): the trained critics in parameter order,
        their state over the trainable entries in parameter order too."""
        with torch.no_grad():
            online, target = torch.empty_like(self.target), torch.empty_like(self.target)
            online[:, self.stacked.layout] = self.theta().detach()
            target[:, self.stacked.layout] = self.target
        state = self.optimizer.state.get(self.leaf, {})
        return online, target, {
            key: self._from_tail(value) if _per_entry(value, self.leaf) else value.clone()
            for key, value in state.items()
        }  # fmt: skip

    def _from_tail(self, values: torch.Tensor) -> torch.Tensor:
        """Trainable entries in layout order -> in parameter order."""
        out = torch.empty_like(values)
        out[:, self.tail] = values
        return out

    def train(self, gradient_steps: int, batch_size: int) -> list[torch.Tensor]:
        """``gradient_steps`` steps on batches of ``model``'s replay buffer; their losses."""
        model, losses = self.model, []
        for start in range(0, gradient_steps, CHUNK):
            steps = min(CHUNK, gradient_steps - start)
            batches = model.replay_buffer.sample_steps(steps, batch_size, env=model._vec_normalize_env)
            losses += [
                self.step(MultiAgentReplayBufferSamples(*(x[i] for x in batches))) for i in range(steps)
            ]
        return losses


class FlatTD(StackedTD):
    """One critic: ``model``'s own Q-network, target network and optimizer state (its optimizer's
    parameters, the Q-network's last ones: the heads, or every parameter with ``train_trunk``),
    read from the modules and written back by :meth:`write_back`."""

    def __init__(self, model: TDLearner) -> None:
        optimizer, params, trainable = (
            model.policy.optimizer,
            list(model.q_net.parameters()),
            trainable_parameters(model),
        )
        states = [optimizer.state.get(p, {}) for p in trainable]
        state = {
            key: torch.cat([s[key].reshape(-1) for s in states])[None]
            if states[0][key].shape == trainable[0].shape else states[0][key]
            for key in states[0]
        } if states[0] else None  # fmt: skip
        super().__init__(
            model,
            parameters_to_vector(params).detach()[None],
            parameters_to_vector(model.q_net_target.parameters()).detach()[None],
            torch.tensor([model.gamma]),
            torch.tensor([False]),
            state,
        )

    def write_back(self) -> None:
        """The trained parameters, the optimizer's state and the target network into the modules."""
        online, target, state = self.result()
        with torch.no_grad():
            copy_into(self.trainable, online[0, self.offset :])
            copy_into(list(self.model.q_net_target.parameters()), target[0])
        offset = 0
        for p in self.trainable:
            self.model.policy.optimizer.state[p] = {
                key: value[0, offset : offset + p.numel()].view_as(p).clone()
                if _per_entry(value, self.leaf)
                else value.clone()
                for key, value in state.items()
            }
            offset += p.numel()


def trainable_parameters(model: TDLearner) -> list[torch.Tensor]:
    """The parameters ``model``'s optimizer trains: they must be one group over the Q-network's
    last parameters (the heads, or all of them with ``train_trunk``), what a flat tail can hold."""
    optimizer, params = model.policy.optimizer, list(model.q_net.parameters())
    trainable = [p for group in optimizer.param_groups for p in group["params"]]
    if len(optimizer.param_groups) != 1 or [id(p) for p in params[len(params) - len(trainable) :]] != [
        id(p) for p in trainable
    ]:
        raise ValueError("MultiHeadDQN.train needs one optimizer group over the Q-network's last parameters")
    return trainable


def train_steps(model: TDLearner, gradient_steps: int, batch_size: int) -> list[torch.Tensor]:
    """``gradient_steps`` fused TD steps of ``model``'s own Q-network; their losses."""
    td = FlatTD(model)
    losses = td.train(gradient_steps, batch_size)
    td.write_back()
    return losses


def _per_entry(value: Any, like: torch.Tensor) -> bool:
    """Whether an optimizer state value holds one entry per trained entry (exp_avg, say), not a
    scalar (step): its last dimension is the leaf's."""
    return isinstance(value, torch.Tensor) and value.dim() == 2 and value.shape[1:] == like.shape[1:]


def copy_into(params: list[torch.Tensor], flat: torch.Tensor) -> None:
    """Copy the flat vector ``flat`` into ``params``, in order (not torch's ``vector_to_parameters``,
    which makes the parameters views of the caller's tensor)."""
    for p, chunk in zip(params, flat.split([p.numel() for p in params]), strict=True):
        p.copy_(chunk.view_as(p))
