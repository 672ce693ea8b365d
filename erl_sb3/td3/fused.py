"""The written-out :meth:`MultiHeadTD3.train <erl_sb3.td3.MultiHeadTD3.train>` step: the same
updates as the autograd step, to float rounding, without autograd, for the default networks
(linear actor heads on the observation or on a frozen trunk, plain ReLU critics, Adam).

The two critics are held as one flat (2, P) tensor and run as one batched MLP (``baddbmm``), their
gradients written out layer by layer; the targets are flat tensors updated in place. The actor's
loss needs, for each agent i, dQ_1,i / da_i only (MADDPG's own-action gradient, which the autograd
step gets from one critic pass over N copies of the batch): here it is the diagonal of the
critic's input Jacobian, one pass back from all N outputs at once through the critic's ReLU
masks, about a fifth of the copies' arithmetic. The heads' gradient then follows atan2 in closed
form. Adam steps through its fused kernel, called directly (:mod:`erl_sb3.utils.adam`); the
batches of all steps are drawn up front, the rows ``sample`` would draw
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
from erl_sb3.td3.policies import critic_inputs, heading_angles, scaled_actions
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


def own_action_gradient(layers: Layers, hidden: list[torch.Tensor], first: int, n: int) -> torch.Tensor:
    """(N, B, 2) dQ_i / d(cos a_i, sin a_i) for each agent i, from one critic's (K = 1) hidden
    activations on a batch: the diagonal blocks of its input Jacobian, whose columns ``first`` +
    i and ``first`` + N + i hold agent i's cos and sin. Agent-major, so that each layer's pass
    back is one matrix product over all N seeds ((N, 1, 2) for a linear critic)."""
    weights = [w[0] for w, _ in layers]
    if len(layers) == 1:  # Q_i's gradient in the input is the layer's row i
        grad = torch.eye(n, dtype=weights[0].dtype, device=weights[0].device)[:, None, :]
    else:
        grad = weights[-1][:, None, :]  # (N, 1, H): each Q_i's seed, through the last layer
        for j in reversed(range(len(layers) - 1)):
            grad = grad * (hidden[j][0] > 0)  # (N, B, H)
            if j:
                grad = grad @ weights[j]
    # (N, H, 2): agent i's cos and sin columns of the input layer
    return grad @ weights[0][:, first : first + 2 * n].reshape(-1, 2, n).permute(2, 0, 1)


def applies(model: Any) -> bool:
    """Whether ``model``'s networks and optimizers are ones the written-out step covers: headings
    (a box's tanh is not written out), the actor's trainable parameters are its linear heads (no
    head MLP, not decentralized, a frozen or absent ReLU trunk), the critics plain ReLU MLPs on the flattened observation, both optimizers
    one group of Adam, on a device with Adam's fused kernel, and a loss with a written-out gradient."""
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
        and actor.periodic
        and fused_adam_available(model.device)
        and not actor.decentralized
        and all(relu_mlp_shapes(head) is not None and len(head) == 1 for head in actor.heads)
        and (not actor.net_arch or relu_mlp_shapes(actor.trunk, trunk=True) is not None)
        and isinstance(actor.features_extractor, FlattenExtractor)
        and isinstance(critic.features_extractor, FlattenExtractor)
        and not critic.share_features_extractor
        and shapes is not None
        and all(relu_mlp_shapes(q) == shapes for q in critic.q_networks)
        and plain_adam(actor.optimizer, list(actor.heads.parameters()))
        and plain_adam(critic.optimizer, list(critic.parameters()))
    )


class FusedTD3:
    """``model``'s actor heads, critics, targets and Adam states as flat tensors, trained by the
    written-out step (where :func:`applies`) and written back by :meth:`write_back`."""

    def __init__(self, model: Any) -> None:
        self.model = model
        actor, critic = model.actor, model.critic
        self.n, self.k = actor.n_agents, critic.n_critics
        # The critics: one flat (K * P) tensor; its layers and its targets', views.
        self.critic_params = list(critic.parameters())
        self.critic = parameters_to_vector(self.critic_params).detach().clone()
        self.critic_target = parameters_to_vector(model.critic_target.parameters()).detach().clone()
        shapes = relu_mlp_shapes(critic.q_networks[0])
        self.critic_layers = stacked_layers(self.critic, shapes, self.k)
        self.critic_target_layers = stacked_layers(self.critic_target, shapes, self.k)
        self.first_action = shapes[0][1] - 2 * self.n  # where critic_inputs puts agent 0's cos
        # The actor: one flat vector (the trunk, then the heads: the leaf, a view of its tail).
        self.actor_params, self.heads_params = list(actor.parameters()), list(actor.heads.parameters())
        self.actor = parameters_to_vector(self.actor_params).detach().clone()
        self.actor_target = parameters_to_vector(model.actor_target.parameters()).detach().clone()
        self.trunk_size = self.actor.numel() - sum(p.numel() for p in self.heads_params)
        self.heads = self.actor[self.trunk_size :]
        self.trunk_shapes = relu_mlp_shapes(actor.trunk, trunk=True) if actor.net_arch else []
        width = actor.heads[0][0].in_features
        self.actor_layers, self.actor_target_layers = (
            self._actor_layers(flat, width) for flat in (self.actor, self.actor_target)
        )
        self.critic_state = flat_adam_state(critic.optimizer, self.critic_params)
        self.actor_state = flat_adam_state(actor.optimizer, self.heads_params)

    def _actor_layers(
        self, flat: torch.Tensor, width: int
    ) -> tuple[Layers, tuple[torch.Tensor, torch.Tensor]]:
        """(the trunk's layers (K = 1), the heads' (W (N, 2, latent), b (N, 2))), views of ``flat``."""
        trunk = stacked_layers(flat[: self.trunk_size], self.trunk_shapes, 1)
        ((w, b),) = stacked_layers(flat[self.trunk_size :], [(2, width)], self.n)
        return trunk, (w, b)

    def _latent_and_heading(
        self, layers: tuple[Layers, Any], obs: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The trunk's output (B, latent) and the heads' 2-D headings (B, N, 2) on ``obs``."""
        trunk, (w, b) = layers
        latent = forward(trunk, obs[None], relu_last=True)[0][0] if trunk else obs
        return latent, torch.einsum("bd,nkd->bnk", latent, w) + b

    def _critic_input(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """(K, B, in): the critics' input (:func:`~erl_sb3.td3.policies.critic_inputs`), for every critic."""
        return critic_inputs(obs, actions).expand(self.k, -1, -1)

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
        heading = self._latent_and_heading(self.actor_target_layers, data.next_observations)[1]
        next_actions = model.smoothed_actions(scaled_actions(heading, None), noise)
        next_q = forward(self.critic_target_layers, self._critic_input(data.next_observations, next_actions))
        target = model.clipped_double_q(data, next_q[0])
        x = self._critic_input(data.observations, data.actions)
        q, hidden = forward(self.critic_layers, x)
        loss = model.taken_losses(q, target.expand_as(q), weights).sum()
        return loss, backward(self.critic_layers, x, hidden, model.taken_loss_gradient(q, target, weights))

    def actor_step(self, data: MultiAgentReplayBufferSamples, weights: torch.Tensor) -> torch.Tensor:
        """One update of the actor's heads (each ascends its own agent's Q_1,i in its own action),
        then the Polyak updates of both targets; the actor's loss summed over the agents."""
        model = self.model
        loss, grad = self.actor_gradient(data, weights)
        fused_adam_step(self.heads, grad.view(-1), self.actor_state, model.actor.optimizer.param_groups[0])
        polyak_update([self.critic, self.actor], [self.critic_target, self.actor_target], model.tau)
        return loss

    def actor_gradient(
        self, data: MultiAgentReplayBufferSamples, weights: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(the actor's loss, its gradient (N, 2 latent + 2) in the heads' parameters) on ``data``."""
        latent, h = self._latent_and_heading(self.actor_layers, data.observations)
        theta = heading_angles(h)  # (B, N)
        first = [(w[:1], b[:1]) for w, b in self.critic_layers]
        q, hidden = forward(first, self._critic_input(data.observations, theta / math.pi)[:1])
        d_cos_sin = own_action_gradient(first, hidden, self.first_action, self.n).transpose(0, 1)
        d_theta = -weights * (theta.cos() * d_cos_sin[..., 1] - theta.sin() * d_cos_sin[..., 0])
        d_h = (d_theta / (h * h).sum(-1)).unsqueeze(-1) * torch.stack([-h[..., 1], h[..., 0]], -1)  # atan2's
        grad = torch.cat([torch.einsum("bnk,bd->nkd", d_h, latent).flatten(1), d_h.sum(0)], 1)
        return -(q[0] * weights).sum(), grad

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
        set_flat_adam_state(model.actor.optimizer, self.heads_params, self.actor_state)
