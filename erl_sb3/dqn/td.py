"""The fused TD step of :meth:`MultiHeadDQN.train`, for one critic or a stack of them: a train
call's steps on K critics' trainable parameters held as one (K, D_trainable) leaf.

Per step the target networks on s' (with the online ones beside them, for double-DQN targets) run
as one population without gradients, and the online networks on s as one with them, both through
:class:`~erl_sb3.dqn.stacked.StackedQ`; the optimizer steps one tensor; each critic's gradient is
clipped to its own norm; the Polyak update is two in-place ops on the flat targets; no value is
read back to the host. Where only linear heads train (the train defaults' networks: heads on
the observation or on a frozen trunk, optionally Heading or Dueling), the step is written out
without autograd: the heads' outputs make the action values through a fixed linear map, so the
loss's gradient in the weights is one product (:meth:`StackedTD._linear_step`); other networks
take the autograd step. Adam steps through its fused kernel, called directly (Optimizer.step's
bookkeeping costs more than the kernel on tensors this small). With ``compile``, whole blocks of
:data:`BLOCK` written-out steps run as one ``torch.compile`` graph with Adam written out
(:func:`_linear_block`): about 1.8x faster on CPU, the same updates to float rounding.
Each critic has its own discount, or learns Monte-Carlo targets: the
stored return of the rest of its episode (:attr:`MultiAgentReplayBufferSamples.returns`), rows
without one left out. The batches of all steps are drawn up front
(:meth:`~erl_sb3.dqn.buffers.MultiAgentReplayBuffer.sample_steps`, the rows ``sample`` would draw).

:class:`FlatTD` is the one-critic case on the modules of a :class:`MultiHeadDQN`: the
parameters, the optimizer's state and the target network are read from them and written back at
the end, so saving, loading and the EA see the usual per-parameter tensors. Elementwise this is
the per-parameter step; only sums (the batched products, the gradient norm) may round differently.
A portfolio (:class:`~erl_sb3.merl.learners.PortfolioLearner`) keeps K critics as tensors and
trains them through :class:`StackedTD` at about the cost of one.
"""

from __future__ import annotations

import functools
from typing import Any, Protocol

import torch
from torch.nn import functional as F
from torch.nn.utils import parameters_to_vector

from erl_sb3.dqn.buffers import MultiAgentReplayBufferSamples
from erl_sb3.dqn.stacked import StackedQ
from erl_sb3.utils.adam import (
    flat_adam_state,
    fused_adam_available,
    fused_adam_step,
    init_adam_state,
    set_flat_adam_state,
)
from erl_sb3.utils.compiling import CompiledOrPlain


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
    compile: bool | str
    _n_updates: int
    _vec_normalize_env: Any

    def td_target_values(
        self, data: Any, next_target: torch.Tensor, next_online: torch.Tensor | None,
        gamma: float | torch.Tensor | None = None, action_dim: int = -1,
    ) -> torch.Tensor: ...  # fmt: skip

    def td_losses(
        self, q: torch.Tensor, target: torch.Tensor, data: Any, mask: torch.Tensor | None = None
    ) -> torch.Tensor: ...

    def td_weights(
        self, data: Any, mask: torch.Tensor | None = None, batch_dim: int = -2
    ) -> torch.Tensor: ...

    def taken_losses(
        self, q_taken: torch.Tensor, target: torch.Tensor, weights: torch.Tensor, batch_dim: int = -2
    ) -> torch.Tensor: ...

    def taken_loss_gradient(
        self, q_taken: torch.Tensor, target: torch.Tensor, weights: torch.Tensor
    ) -> torch.Tensor: ...


#: Steps whose batches are drawn and converted at once (bounds the memory: 256 batches of 256).
CHUNK = 256
#: TD steps in one compiled block (:func:`_linear_block`, unrolled: compiling takes longer as it
#: grows). At the default network, 1 thread, blocks of 1, 2, 4 and 8 steps took 0.28-0.32,
#: 0.20-0.21, 0.18-0.20 and 0.17 ms a step, after 1.6-2.5, 2.7-3.9, 6.7 and 12 s of compiling
#: from a cold cache (docs/guide/performance.md); eager, 0.30-0.37 ms.
BLOCK = 4
#: ``compile="auto"`` compiles once the model has taken this many TD steps: a compiled step saves
#: about 0.15 ms, so compiling (about 7 s from a cold cache, 1 s with inductor's cache warm) pays
#: after 10^4 to 5·10^4 steps, and short runs (tests, quick trials) never compile.
COMPILE_AFTER = 10_000


def valid_compile(setting: Any) -> bool:
    """Whether ``setting`` is one :func:`compiles` reads: True, False or ``"auto"``."""
    return isinstance(setting, bool) or setting == "auto"


def compiles(setting: bool | str, model: Any) -> bool:
    """Whether a compile setting (True, False or ``"auto"``) compiles now, for a learner whose
    critic is ``model``: ``auto`` once it has taken :data:`COMPILE_AFTER` TD steps. The TD step
    and the distillation (``merl.distill_compile``) share the rule, so that a run pays the
    process's first compile once, where it pays."""
    return model._n_updates >= COMPILE_AFTER if setting == "auto" else bool(setting)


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
    :param autograd: take the autograd step even where the written-out one applies (the
        reference the written-out step is tested against).
    :param compile: run the written-out step with Adam in blocks of :data:`BLOCK` steps through
        ``torch.compile`` (:func:`_linear_block`), where it applies (Adam without amsgrad or
        maximize); the steps past a call's last whole block take the eager step. ``"auto"``: once
        the model has taken :data:`COMPILE_AFTER` steps. None: the model's ``compile``.
    """

    def __init__(
        self, model: TDLearner, online: torch.Tensor, target: torch.Tensor,
        gammas: torch.Tensor, monte_carlo: torch.Tensor, state: dict[str, torch.Tensor] | None = None,
        autograd: bool = False, compile: bool | str | None = None,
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
        # Where only fused linear heads train, the step is written out (_linear_step), no autograd.
        heads = self.stacked.spec[1][0] if self.stacked.head_map is not None else None
        self.linear = (  # decentralized heads read one latent each: the written-out step reads one for all
            not autograd
            and heads is not None
            and self.leaf.shape[1] == sum(t.numel() for t in heads)
            and not model.q_net.decentralized
        )
        if self.linear:
            # Views of the leaf and the targets, which follow their in-place updates.
            self.heads, self.target_layers = self._views(self.leaf.detach(), self.target)
            self.trunk = self.stacked.from_layout(self.theta().detach())[0]  # frozen: a copy will do
            self.rows = self.stacked.head_map.T.contiguous().to(device)  # row a: action a's value from z
        optimizer = model.policy.optimizer
        hyper = {k: v for k, v in optimizer.param_groups[0].items() if k != "params"}
        if (
            isinstance(optimizer, torch.optim.Adam | torch.optim.AdamW)
            and hyper.get("fused") is None
            and not hyper.get("foreach")
            and fused_adam_available(device)
        ):
            hyper["fused"] = True  # unless chosen: one kernel, the same arithmetic as the per-parameter loop
        self.optimizer = type(optimizer)([self.leaf], **hyper)
        # Adam's fused kernel, called directly: on a tensor this small Optimizer.step's bookkeeping
        # costs several times the kernel (about 0.1 ms a step in the training loop).
        self.fused_adam = (
            type(optimizer) is torch.optim.Adam
            and bool(hyper.get("fused"))
            and not (hyper.get("capturable") or hyper.get("differentiable"))
        )
        applies = self.linear and self.fused_adam and not (hyper["amsgrad"] or hyper["maximize"])
        compiled = applies and compiles(model.compile if compile is None else compile, model)
        self.block = _compiled_block() if compiled else None
        if state:  # (the fused kernel wants its step count on the parameters' device, as Adam puts it)
            self.optimizer.state[self.leaf] = {
                key: value[:, self.tail] if _per_entry(value, self.leaf) else value.to(device).clone()
                for key, value in state.items()
            }

    def theta(self, trainable: torch.Tensor | None = None) -> torch.Tensor:
        """The critics' whole online vectors (K, D), in layout order, the trainable part the leaf
        (or ``trainable``, the values a compiled block holds for it)."""
        trainable = self.leaf if trainable is None else trainable
        return torch.cat([self.frozen, trainable], 1) if self.offset else trainable

    def polyak_rate(self, n_updates: int) -> float:
        """The Polyak rate of the target update after gradient step ``n_updates``: ``tau`` every
        ``target_update_interval`` steps, 0 (no update) between."""
        model = self.model
        return model.tau if n_updates % model.target_update_interval == 0 else 0.0

    def step(self, data: MultiAgentReplayBufferSamples) -> torch.Tensor:
        """One TD update of every critic on the batch ``data`` through autograd; returns the loss
        summed over the critics (a tensor: nothing is synced)."""
        model, stacked, theta = self.model, self.stacked, self.theta()
        with torch.no_grad():  # the target networks on s' and, for double-DQN, the online ones too
            nets = torch.cat([theta.detach(), self.target]) if model.double_q else self.target
            q_next = stacked.q_values(
                stacked.from_layout(nets), data.next_observations.expand(len(nets), -1, -1)
            )
            target = self._targets(data, q_next[-self.k :], q_next[: self.k] if model.double_q else None)
            mask = self._known(data)
        q = stacked.q_values(stacked.from_layout(theta), data.observations.expand(self.k, -1, -1))
        loss = model.td_losses(q, target, data, mask).sum()
        self.leaf.grad = None  # what zero_grad() does, without its overhead
        loss.backward()
        self._update()
        return loss.detach()

    def _views(
        self, heads: torch.Tensor, target: torch.Tensor
    ) -> tuple[tuple[torch.Tensor, torch.Tensor], tuple[list, tuple[torch.Tensor, torch.Tensor]]]:
        """Linear heads: the (W (K, in, out), b (K, 1, out)) views of the trainable entries
        ``heads``, and the target networks' trunk layers and heads, views of ``target``."""
        (_, n_in, width), k = self.stacked.spec[1][0][0].shape, self.k
        target_trunk, (target_heads, *_) = self.stacked.from_layout(target)
        w_b = heads[:, : n_in * width].view(k, n_in, width), heads[:, n_in * width :].view(k, 1, width)
        return w_b, (target_trunk, target_heads[0])

    def _linear_gradient(
        self, heads: tuple[torch.Tensor, torch.Tensor], target_layers: tuple[list, tuple[torch.Tensor, torch.Tensor]],
        data: MultiAgentReplayBufferSamples, rows: torch.Tensor, weights: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:  # fmt: skip
        """(loss, gradient in the trainable entries) of :meth:`step`, written out for fused linear
        heads, the only entries that train (``heads`` and ``target_layers`` as :meth:`_views`
        gives them): their outputs z = latent W + b make the action values through the fixed
        :attr:`StackedQ.head_map`, so the taken action's value is z . ``rows`` (that action's row
        of the map) and the loss's gradient in z is its gradient in that value times ``rows``.
        Everything is laid out with the batch last, as :meth:`_transposed` gives the data: values
        (K, N, A, B), ``rows`` (N, out, B), ``weights`` (the rows' :meth:`~MultiHeadDQN.td_weights`)
        and the data's per-agent fields (N, B), so that the reductions over actions and outputs run
        along contiguous rows (compiled, about twice as fast as batch-major). A pure function of
        its inputs, so that :func:`_linear_block` can compile it."""
        model, k, head_map_t = self.model, self.k, self.rows  # (A, out)
        (n, out, batch), (w, b), (target_trunk, (w_target, b_target)) = rows.shape, heads, target_layers

        def outputs(
            trunk: list, w: torch.Tensor, b: torch.Tensor, obs: torch.Tensor
        ) -> tuple[torch.Tensor, torch.Tensor]:
            """The latent (K, B, in) of ``obs`` and the heads' outputs on it, (K, N, out, B)."""
            latent = StackedQ._apply(trunk, obs.expand(k, -1, -1))
            return latent, torch.baddbmm(b.mT, w.mT, latent.mT).view(k, n, out, batch)

        online_next = None
        if model.double_q:
            online_next = head_map_t @ outputs(self.trunk, w, b, data.next_observations)[1]
        next_target = head_map_t @ outputs(target_trunk, w_target, b_target, data.next_observations)[1]
        target = self._targets(data, next_target, online_next, action_dim=-2)
        latent, z = outputs(self.trunk, w, b, data.observations)
        q_taken = (z * rows).sum(-2)  # (K, N, B)
        loss = model.taken_losses(q_taken, target, weights, batch_dim=-1).sum()
        dz = (model.taken_loss_gradient(q_taken, target, weights).unsqueeze(-2) * rows).view(
            k, n * out, batch
        )
        return loss, torch.cat([(dz @ latent).mT.flatten(1), dz.sum(-1)], 1)

    def _linear_step(
        self, data: MultiAgentReplayBufferSamples, rows: torch.Tensor, weights: torch.Tensor
    ) -> torch.Tensor:
        """:meth:`step` written out for fused linear heads (:meth:`_linear_gradient`): the same
        update to float rounding, in about a third of the ops."""
        with torch.no_grad():
            loss, self.leaf.grad = self._linear_gradient(self.heads, self.target_layers, data, rows, weights)
        self._update()
        return loss

    def _linear_steps(
        self, data: MultiAgentReplayBufferSamples, rows: torch.Tensor, weights: torch.Tensor
    ) -> list[torch.Tensor]:
        """:meth:`_linear_step` on each of the batches ``data`` (steps, ...), whole blocks of
        :data:`BLOCK` steps through the compiled :func:`_linear_block` where :attr:`block`; their
        losses."""
        steps, losses = len(rows), []
        whole = steps - steps % BLOCK if self.block is not None else 0
        if whole:
            group, model = self.optimizer.param_groups[0], self.model
            state = self.optimizer.state[self.leaf]
            if not state:
                self._init_adam_state()
            hyper = torch.tensor([group["lr"], *group["betas"], group["eps"], group["weight_decay"],
                                  model.max_grad_norm], device=self.leaf.device)  # fmt: skip
            polyak = [self.polyak_rate(model._n_updates + i + 1) for i in range(whole)]
            taus = torch.tensor(polyak, device=self.leaf.device).view(-1, BLOCK)
            leaf = self.leaf.detach()
            tensors = (leaf, self.target, state["exp_avg"], state["exp_avg_sq"], state["step"])
            for i, start in enumerate(range(0, whole, BLOCK)):
                part = slice(start, start + BLOCK)
                *out, block_losses = self.block(
                    self, *tensors, hyper, taus[i], batch_at(data, part), rows[part], weights[part],
                )  # fmt: skip
                for x, new in zip(tensors, out, strict=True):
                    x.copy_(new)
                losses += block_losses.unbind()
            model._n_updates += whole
        for i in range(whole, steps):
            losses.append(self._linear_step(batch_at(data, i), rows[i], weights[i]))
        return losses

    def _targets(
        self, data: MultiAgentReplayBufferSamples, next_target: torch.Tensor, next_online: torch.Tensor | None,
        action_dim: int = -1,
    ) -> torch.Tensor:  # fmt: skip
        """(K, B, N) each critic's targets from its target network's values on s' (and, for
        double-DQN, its online network's), or the stored returns for Monte-Carlo critics
        (``action_dim=-2``: (K, N, B), from values (K, N, A, B))."""
        target = self.model.td_target_values(data, next_target, next_online, self.gammas, action_dim)
        return torch.where(self.monte_carlo, data.returns.nan_to_num(), target) if self.any_mc else target

    def _known(self, data: MultiAgentReplayBufferSamples) -> torch.Tensor | None:
        """(..., K, B, N) where the targets hold (in the written-out step's layout (..., K, N, B)):
        Monte-Carlo critics leave out the rows without a stored return (None: everywhere)."""
        if not self.any_mc:
            return None
        return torch.where(self.monte_carlo, data.returns.isfinite().unsqueeze(-3), True)

    def _update(self) -> None:
        """The step after the gradient: each critic's clipped to its own norm, the optimizer's
        step, and the Polyak update of the targets."""
        model = self.model
        with torch.no_grad():
            self.leaf.grad.mul_(clip_factor(self.leaf.grad, model.max_grad_norm))
        if self.fused_adam:
            self._adam_step()
        else:
            self.optimizer.step()
        model._n_updates += 1
        if rate := self.polyak_rate(model._n_updates):
            with torch.no_grad():  # as SB3's polyak_update: target * (1 - tau) + tau * online
                self.target.mul_(1 - rate).add_(self.theta().detach(), alpha=rate)

    def _adam_step(self) -> None:
        """``torch.optim.Adam(fused=True).step()`` on the leaf, its kernel called directly."""
        leaf = self.leaf
        fused_adam_step(leaf.detach(), leaf.grad, self.optimizer.state[leaf], self.optimizer.param_groups[0])

    def _init_adam_state(self) -> None:
        """Adam's state for the leaf, made as Adam makes it on its first step."""
        amsgrad = self.optimizer.param_groups[0]["amsgrad"]
        self.optimizer.state[self.leaf].update(init_adam_state(self.leaf.detach(), amsgrad))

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
            if not self.linear:
                losses += [self.step(batch_at(batches, i)) for i in range(steps)]
                continue
            # What only the batches decide, for all of the chunk's steps at once.
            batches = _transposed(batches)
            rows = F.embedding(batches.actions, self.rows)  # (steps, B, N, out): the taken actions' rows
            rows = rows.permute(0, 2, 3, 1).contiguous()  # (steps, N, out, B)
            mask = self._known(batches)
            weights = model.td_weights(batches._replace(alive=batches.alive.unsqueeze(1)), mask, batch_dim=-1)
            weights = weights if mask is not None else weights.squeeze(1)
            losses += self._linear_steps(batches, rows, weights)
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
        state = {
            key: value[None] if value.dim() else value
            for key, value in flat_adam_state(optimizer, trainable).items()
        }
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
        flat = {key: value[0] if _per_entry(value, self.leaf) else value for key, value in state.items()}
        set_flat_adam_state(self.model.policy.optimizer, self.trainable, flat)


def _linear_block(
    td: StackedTD, heads: torch.Tensor, target: torch.Tensor, exp_avg: torch.Tensor,
    exp_avg_sq: torch.Tensor, step: torch.Tensor, hyper: torch.Tensor, taus: torch.Tensor,
    data: MultiAgentReplayBufferSamples, rows: torch.Tensor, weights: torch.Tensor,
) -> tuple[torch.Tensor, ...]:  # fmt: skip
    """``len(taus)`` steps of :meth:`StackedTD._linear_step` as one pure function, for
    ``torch.compile`` to fuse into a few loops: the gradient (:meth:`StackedTD._linear_gradient`)
    clipped as there, Adam written out (``torch.optim.Adam``'s arithmetic; the fused kernel cannot
    be traced), the Polyak update at rate ``taus[i]`` (0: none at that step). ``hyper``: lr,
    beta1, beta2, eps, weight decay and the gradient-norm bound, a tensor, so that a scheduled
    learning rate does not compile again. The trainable entries, targets and Adam state after
    the steps, and each step's loss."""
    lr, beta1, beta2, eps, weight_decay, max_norm = hyper.unbind()
    losses = []
    for i in range(len(taus)):
        loss, grad = td._linear_gradient(*td._views(heads, target), batch_at(data, i), rows[i], weights[i])
        grad = grad * clip_factor(grad, max_norm) + weight_decay * heads
        step = step + 1
        exp_avg = exp_avg.lerp(grad, 1 - beta1)
        exp_avg_sq = exp_avg_sq * beta2 + grad * grad * (1 - beta2)
        denom = exp_avg_sq.sqrt() / (1 - beta2**step).sqrt() + eps
        heads = heads - lr / (1 - beta1**step) * exp_avg / denom
        target = target * (1 - taus[i]) + td.theta(heads) * taus[i]  # SB3's polyak_update
        losses.append(loss)
    return heads, target, exp_avg, exp_avg_sq, step, torch.stack(losses)


@functools.cache
def _compiled_block() -> CompiledOrPlain:
    """:func:`_linear_block` through ``torch.compile``, made once per process (it compiles on first
    use, about 7 s, and again for each new shape or setting; inductor's cache on disk makes it
    about 1 s in a later process)."""
    return CompiledOrPlain(_linear_block, "taking TD steps without it")


def clip_factor(grad: torch.Tensor, max_norm: float | torch.Tensor) -> torch.Tensor:
    """(K, 1) what ``clip_grad_norm_`` scales each critic's gradient (K, D) by: its own norm's."""
    return (max_norm / (torch.linalg.vector_norm(grad, dim=1, keepdim=True) + 1e-6)).clamp(max=1.0)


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


def batch_at(data: MultiAgentReplayBufferSamples, index: int | slice) -> MultiAgentReplayBufferSamples:
    """The batches ``data`` (steps, ...) at ``index``: one step's batch, or a block's."""
    return MultiAgentReplayBufferSamples(*(x[index] for x in data))


def _transposed(batches: MultiAgentReplayBufferSamples) -> MultiAgentReplayBufferSamples:
    """Batches (steps, B, ...) with their per-agent fields (steps, B, N) laid out (steps, N, B),
    the written-out step's layout (:meth:`StackedTD._linear_gradient`); the observations and
    actions as they were."""
    return batches._replace(**{
        name: getattr(batches, name).transpose(1, 2).contiguous() for name in ("dones", "rewards", "alive", "returns")
    })  # fmt: skip


def _per_entry(value: Any, like: torch.Tensor) -> bool:
    """Whether an optimizer state value holds one entry per trained entry (exp_avg, say), not a
    scalar (step): its last dimension is the leaf's."""
    return isinstance(value, torch.Tensor) and value.dim() == 2 and value.shape[1:] == like.shape[1:]


def copy_into(params: list[torch.Tensor], flat: torch.Tensor) -> None:
    """Copy the flat vector ``flat`` into ``params``, in order (not torch's ``vector_to_parameters``,
    which makes the parameters views of the caller's tensor)."""
    for p, chunk in zip(params, flat.split([p.numel() for p in params]), strict=True):
        p.copy_(chunk.view_as(p))
