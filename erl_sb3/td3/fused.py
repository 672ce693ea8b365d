"""The written-out :meth:`MultiHeadTD3.train <erl_sb3.td3.MultiHeadTD3.train>` step: the same
updates as the autograd step, to float rounding, without autograd, for the default networks
(linear actor heads on the observation or on a ReLU trunk, frozen or trained, shared over the
joint observation or run on each agent's own; headings or a box's tanh; plain ReLU critics; Adam).

The two critics are held as one flat (2, P) tensor and run as one batched MLP (``baddbmm``), their
gradients written out layer by layer; the targets are flat tensors updated in place. The actor's
loss needs, for each agent i, dQ_1,i / da_i only (MADDPG's own-action gradient, which the autograd
step gets from one critic pass over N copies of the batch): here it is the diagonal of the
critic's input Jacobian, one pass back from all N outputs at once through the critic's ReLU
masks, about a fifth of the copies' arithmetic. The heads' gradient then follows atan2
(headings) or tanh (a box) in closed form, and a trained trunk's is its pass back from the heads.
Adam steps through its fused kernel, called directly (:mod:`erl_sb3.utils.adam`); the batches of
all steps are drawn up front, the rows ``sample`` would draw
(:meth:`~erl_sb3.dqn.buffers.MultiAgentReplayBuffer.sample_steps`), and the target-policy noise
is drawn step by step as the autograd step draws it, so a seed gives the same numbers either way.
Everything is read from the model's modules and optimizers and written back at the end.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.utils import polyak_update
from torch import nn
from torch.nn.utils import parameters_to_vector

from erl_sb3.dqn.buffers import MultiAgentReplayBufferSamples
from erl_sb3.dqn.multihead_dqn import LOSS_GRADIENTS, MultiHeadDQN
from erl_sb3.dqn.td import CHUNK, batch_at, copy_into
from erl_sb3.td3.policies import critic_inputs, scaled_actions
from erl_sb3.utils.adam import flat_adam_state, fused_adam_available, fused_adam_step, set_flat_adam_state

#: (weight (K, out, in), bias (K, out)) of each layer of K stacked MLPs: views of a flat tensor.
Layers = list[tuple[torch.Tensor, torch.Tensor]]


def relu_mlp_shapes(net: nn.Module, trunk: bool = False) -> list[tuple[int, int]] | None:
    """(out, in) of each linear layer of a plain MLP (Linear, ReLU, ..., Linear; a ``trunk``:
    every layer followed by its ReLU), or None for any other module."""
    layers = list(net) if isinstance(net, nn.Sequential) else [net]
    linear = layers[::2]
    if (
        len(layers) % 2 == trunk  # a trunk ends with its ReLU, a critic with its output layer
        or not all(isinstance(m, nn.Linear) and m.bias is not None for m in linear)
        or not all(type(m) is nn.ReLU for m in layers[1::2])
    ):
        return None
    return [(m.out_features, m.in_features) for m in linear]


def stacked_layers(flat: torch.Tensor, shapes: list[tuple[int, int]], k: int) -> Layers:
    """The layers of ``k`` MLPs whose parameters lie in ``flat`` one MLP after another, each in
    parameter order (weight, bias, weight, ...): views that follow ``flat``'s in-place updates."""
    rows, layers, offset = flat.view(k, -1), [], 0
    for out, inp in shapes:
        w = rows[:, offset : offset + out * inp].view(k, out, inp)
        offset += out * inp
        layers.append((w, rows[:, offset : offset + out]))
        offset += out
    return layers


def forward(
    layers: Layers, x: torch.Tensor, relu_last: bool = False
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """The stacked MLPs on ``x`` (K, B, in): their outputs (K, B, out) and each hidden layer's
    activations (after its ReLU), which :func:`backward` and the Jacobian need."""
    hidden = []
    for i, (w, b) in enumerate(layers):
        x = torch.baddbmm(b.unsqueeze(1), x, w.mT)
        if relu_last or i < len(layers) - 1:
            x = x.relu()
            hidden.append(x)
    return x, hidden


def backward(layers: Layers, x: torch.Tensor, hidden: list[torch.Tensor], grad: torch.Tensor) -> torch.Tensor:
    """(K, P) the gradient of the stacked MLPs' parameters, in parameter order, from the gradient
    ``grad`` (K, B, out) in their outputs on ``x`` (:func:`forward`'s ``hidden`` beside)."""
    inputs, parts = [x, *hidden], []
    for i in reversed(range(len(layers))):
        parts += [grad.sum(1), (grad.mT @ inputs[i]).flatten(1)]
        if i:
            grad = (grad @ layers[i][0]) * (hidden[i - 1] > 0)
    return torch.cat(parts[::-1], 1)


def own_columns(inputs: int, n: int, action_size: int | None) -> torch.Tensor:
    """(N, c) the columns of a critic's input (:func:`~erl_sb3.td3.policies.critic_inputs`, of
    ``inputs`` columns) that hold each agent's own action: its cos and sin for headings, its d
    values for a box (``action_size`` d)."""
    if action_size is None:
        agents = torch.arange(n)
        return torch.stack([agents, agents + n], 1) + inputs - 2 * n
    return torch.arange(n * action_size).view(n, action_size) + inputs - n * action_size


def own_action_gradient(layers: Layers, hidden: list[torch.Tensor], columns: torch.Tensor) -> torch.Tensor:
    """(N, B, c) dQ_i / d(agent i's input columns) for each agent i, from one critic's (K = 1)
    hidden activations on a batch: the diagonal blocks of its input Jacobian, agent i's columns
    ``columns[i]`` (:func:`own_columns`). Agent-major, so that each layer's pass back is one matrix
    product over all N seeds ((N, 1, c) for a linear critic)."""
    weights, n = [w[0] for w, _ in layers], columns.shape[0]
    if len(layers) == 1:  # Q_i's gradient in the input is the layer's row i
        grad = torch.eye(n, dtype=weights[0].dtype, device=weights[0].device)[:, None, :]
    else:
        grad = weights[-1][:, None, :]  # (N, 1, H): each Q_i's seed, through the last layer
        for j in reversed(range(len(layers) - 1)):
            grad = grad * (hidden[j][0] > 0)  # (N, B, H)
            if j:
                grad = grad @ weights[j]
    return grad @ weights[0][:, columns].permute(1, 0, 2)  # (N, H, c): agent i's columns of the input layer


def applies(model: Any) -> bool:
    """Whether ``model``'s networks and optimizers are ones the written-out step covers: linear
    actor heads (no head MLP) on the flattened observation or on a ReLU trunk, the critics plain
    ReLU MLPs on the flattened observation, both optimizers one group of Adam over what they train,
    on a device with Adam's fused kernel, and a loss with a written-out gradient."""
    actor, critic = model.actor, model.critic

    def plain_adam(optimizer: torch.optim.Optimizer, params: list[torch.Tensor]) -> bool:
        group = optimizer.param_groups[0]
        return (
            type(optimizer) is torch.optim.Adam
            and len(optimizer.param_groups) == 1
            and [id(p) for p in group["params"]] == [id(p) for p in params]
            and not (group.get("capturable") or group.get("differentiable"))
        )

    shapes = relu_mlp_shapes(critic.q_networks[0])
    return (
        model.loss in LOSS_GRADIENTS
        and fused_adam_available(model.device)
        and all(relu_mlp_shapes(head) is not None and len(head) == 1 for head in actor.heads)
        and (not actor.net_arch or relu_mlp_shapes(actor.trunk, trunk=True) is not None)
        and isinstance(actor.features_extractor, FlattenExtractor)
        and isinstance(critic.features_extractor, FlattenExtractor)
        and not critic.share_features_extractor
        and shapes is not None
        and all(relu_mlp_shapes(q) == shapes for q in critic.q_networks)
        and plain_adam(actor.optimizer, list((actor if model.train_trunk else actor.heads).parameters()))
        and plain_adam(critic.optimizer, list(critic.parameters()))
    )


class FusedTD3:
    """``model``'s actor, critics, targets and Adam states as flat tensors, trained by the
    written-out step (where :func:`applies`) and written back by :meth:`write_back`."""

    def __init__(self, model: Any) -> None:
        self.model = model
        actor, critic = model.actor, model.critic
        self.n, self.k = actor.n_agents, critic.n_critics
        self.action_size, self.decentralized = actor.action_size, actor.decentralized
        # The critics: one flat (K * P) tensor; its layers and its targets', views.
        self.critic_params = list(critic.parameters())
        self.critic = parameters_to_vector(self.critic_params).detach().clone()
        self.critic_target = parameters_to_vector(model.critic_target.parameters()).detach().clone()
        shapes = relu_mlp_shapes(critic.q_networks[0])
        self.critic_layers = stacked_layers(self.critic, shapes, self.k)
        self.critic_target_layers = stacked_layers(self.critic_target, shapes, self.k)
        self.columns = own_columns(shapes[0][1], self.n, self.action_size).to(self.critic.device)
        # The actor: one flat vector (the trunk, then the heads: a view of its tail); what its
        # optimizer trains is the whole vector (train_trunk) or the heads.
        self.actor_params = list(actor.parameters())
        self.actor = parameters_to_vector(self.actor_params).detach().clone()
        self.actor_target = parameters_to_vector(model.actor_target.parameters()).detach().clone()
        heads_params = list(actor.heads.parameters())
        self.trunk_size = self.actor.numel() - sum(p.numel() for p in heads_params)
        self.heads = self.actor[self.trunk_size :]
        self.trained_params = self.actor_params if model.train_trunk else heads_params
        self.trained = self.actor if model.train_trunk else self.heads
        self.trunk_shapes = relu_mlp_shapes(actor.trunk, trunk=True) if actor.net_arch else []
        width = actor.heads[0][0].in_features
        self.actor_layers, self.actor_target_layers = (
            self._actor_layers(flat, width) for flat in (self.actor, self.actor_target)
        )
        self.critic_state = flat_adam_state(critic.optimizer, self.critic_params)
        self.actor_state = flat_adam_state(actor.optimizer, self.trained_params)

    def _actor_layers(
        self, flat: torch.Tensor, width: int
    ) -> tuple[Layers, tuple[torch.Tensor, torch.Tensor]]:
        """(the trunk's layers (K = 1), the heads' (W (N, out, latent), b (N, out))), views of ``flat``."""
        trunk = stacked_layers(flat[: self.trunk_size], self.trunk_shapes, 1)
        ((w, b),) = stacked_layers(flat[self.trunk_size :], [(self.actor_out, width)], self.n)
        return trunk, (w, b)

    @property
    def actor_out(self) -> int:
        """Each head's outputs: a heading's 2, a box's d."""
        return self.action_size or 2

    def _actor_pass(
        self, layers: tuple[Layers, Any], obs: torch.Tensor
    ) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor, torch.Tensor]:
        """The actor on ``obs`` (B, F): the trunk's input (1, rows, in) and hidden activations,
        its output (B, latent), or (B, N, latent) decentralized, and the heads' outputs (B, N, out)."""
        trunk, (w, b) = layers
        x = obs.view(obs.shape[0], self.n, -1) if self.decentralized else obs
        rows = x.reshape(1, -1, x.shape[-1])
        hidden = forward(trunk, rows, relu_last=True)[1] if trunk else []
        latent = hidden[-1].view(*x.shape[:-1], -1) if trunk else x
        heads = "bnd,nkd->bnk" if self.decentralized else "bd,nkd->bnk"
        return rows, hidden, latent, torch.einsum(heads, latent, w) + b

    def _critic_input(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """(K, B, in): the critics' input (:func:`~erl_sb3.td3.policies.critic_inputs`), for every critic."""
        return critic_inputs(obs, actions, self.action_size is None).expand(self.k, -1, -1)

    def critic_step(
        self, data: MultiAgentReplayBufferSamples, weights: torch.Tensor, noise: torch.Tensor
    ) -> torch.Tensor:
        """One update of both critics on ``data`` (clipped double-Q targets, ``noise`` the target
        policy's, unclipped); the loss summed over critics and agents."""
        loss, grad = self.critic_gradient(data, weights, noise)
        fused_adam_step(
            self.critic, grad.view(-1), self.critic_state, self.model.critic.optimizer.param_groups[0]
        )
        return loss

    def critic_gradient(
        self, data: MultiAgentReplayBufferSamples, weights: torch.Tensor, noise: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(the critics' loss, its gradient (K, P) in their parameters) on ``data``."""
        model = self.model
        values = self._actor_pass(self.actor_target_layers, data.next_observations)[3]
        next_actions = model.smoothed_actions(scaled_actions(values, self.action_size), noise)
        next_q = forward(self.critic_target_layers, self._critic_input(data.next_observations, next_actions))
        target = model.clipped_double_q(data, next_q[0])
        x = self._critic_input(data.observations, data.actions)
        q, hidden = forward(self.critic_layers, x)
        loss = model.taken_losses(q, target.expand_as(q), weights).sum()
        return loss, backward(self.critic_layers, x, hidden, model.taken_loss_gradient(q, target, weights))

    def actor_step(self, data: MultiAgentReplayBufferSamples, weights: torch.Tensor) -> torch.Tensor:
        """One update of the actor (each head ascends its own agent's Q_1,i in its own action),
        then the Polyak updates of both targets; the actor's loss summed over the agents."""
        model = self.model
        loss, grad = self.actor_gradient(data, weights)
        fused_adam_step(self.trained, grad, self.actor_state, model.actor.optimizer.param_groups[0])
        polyak_update([self.critic, self.actor], [self.critic_target, self.actor_target], model.tau)
        return loss

    def actor_gradient(
        self, data: MultiAgentReplayBufferSamples, weights: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(the actor's loss, its gradient in what its optimizer trains, flat) on ``data``."""
        rows, hidden, latent, values = self._actor_pass(self.actor_layers, data.observations)
        actions = scaled_actions(values, self.action_size)  # (B, N * width)
        first = [(w[:1], b[:1]) for w, b in self.critic_layers]
        q, critic_hidden = forward(first, self._critic_input(data.observations, actions)[:1])
        d_own = own_action_gradient(first, critic_hidden, self.columns).transpose(0, 1)  # (B, N, c)
        d_values = -weights.unsqueeze(-1) * self._through_actions(values, actions, d_own)  # (B, N, out)
        heads = "bnk,bnd->nkd" if self.decentralized else "bnk,bd->nkd"
        grad = torch.cat([torch.einsum(heads, d_values, latent).flatten(1), d_values.sum(0)], 1).view(-1)
        if self.trained is self.actor and hidden:  # a trained trunk's gradient: its pass back from the heads
            w = self.actor_layers[1][0]
            d_latent = torch.einsum("bnk,nkd->bnd" if self.decentralized else "bnk,nkd->bd", d_values, w)
            d_rows = d_latent.reshape(*rows.shape[:-1], -1) * (hidden[-1] > 0)
            grad = torch.cat([backward(self.actor_layers[0], rows, hidden, d_rows).view(-1), grad])
        return -(q[0] * weights).sum(), grad

    def _through_actions(
        self, values: torch.Tensor, actions: torch.Tensor, d_own: torch.Tensor
    ) -> torch.Tensor:
        """(B, N, out) dQ_i / d(head i's outputs) from dQ_i / d(agent i's critic inputs) ``d_own``:
        through (cos, sin) of atan2 for headings, through tanh for a box."""
        if self.action_size is not None:
            return d_own * (1.0 - actions.view_as(values).square())
        theta = math.pi * actions  # (B, N): atan2 of the headings
        d_theta = theta.cos() * d_own[..., 1] - theta.sin() * d_own[..., 0]
        return (d_theta / values.square().sum(-1)).unsqueeze(-1) * torch.stack(
            [-values[..., 1], values[..., 0]], -1
        )

    def train(self, gradient_steps: int, batch_size: int) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """``gradient_steps`` TD3 steps on batches of the model's replay buffer: (critic losses,
        actor losses), one a step and one every ``policy_delay`` steps."""
        model, critic_losses, actor_losses = self.model, [], []
        with torch.no_grad():
            for start in range(0, gradient_steps, CHUNK):
                steps = min(CHUNK, gradient_steps - start)
                batches = model.replay_buffer.sample_steps(steps, batch_size, env=model._vec_normalize_env)
                all_weights = MultiHeadDQN.td_weights(batches)
                for i in range(steps):
                    model._n_updates += 1
                    data = batch_at(batches, i)
                    noise = torch.randn_like(data.actions) * model.target_policy_noise
                    critic_losses.append(self.critic_step(data, all_weights[i], noise))
                    if model._n_updates % model.policy_delay == 0:
                        actor_losses.append(self.actor_step(data, all_weights[i]))
        return critic_losses, actor_losses

    def write_back(self) -> None:
        """The trained parameters, targets and Adam states into the model's modules and optimizers."""
        model = self.model
        with torch.no_grad():
            copy_into(self.critic_params, self.critic)
            copy_into(list(model.critic_target.parameters()), self.critic_target)
            copy_into(self.actor_params, self.actor)
            copy_into(list(model.actor_target.parameters()), self.actor_target)
        set_flat_adam_state(model.critic.optimizer, self.critic_params, self.critic_state)
        set_flat_adam_state(model.actor.optimizer, self.trained_params, self.actor_state)
