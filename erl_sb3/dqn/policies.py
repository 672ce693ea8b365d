"""Shared-trunk, one-head-per-agent Q-network and its DQN policy (paper §III-B, Fig. 3)."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork
from torch import nn

from erl_sb3.utils.compass import action_directions


def _check_action_space(action_space: spaces.Space) -> tuple[int, int]:
    if not isinstance(action_space, spaces.MultiDiscrete) or len(set(action_space.nvec.tolist())) != 1:
        raise ValueError(
            f"MultiHeadQNetwork needs a MultiDiscrete action space with one action count per agent, got {action_space}"
        )
    return len(action_space.nvec), int(action_space.nvec[0])


class Heading(nn.Module):
    """Action values from a 2-D heading h: Q(a) = u_a . h for the unit move direction u_a of each
    of the 8 actions, so the greedy action is the move closest to h. No parameters (a buffer).

    The 8 directions sum to zero, so Σ_a Q(s, a) = 0: alone, a heading cannot hold a state value.
    With ``value=True`` the input is (h, v) and Q(a) = v + u_a . h (the dueling form)."""

    def __init__(self, value: bool = False) -> None:
        super().__init__()
        self.value = value
        self.register_buffer("directions", action_directions().float().T.contiguous(), persistent=False)

    def forward(self, heading: th.Tensor) -> th.Tensor:
        if self.value:
            return heading[..., :2] @ self.directions + heading[..., 2:]
        return heading @ self.directions

    def up_to_a_constant(self, heading: th.Tensor) -> th.Tensor:
        """The action values less the state's v, which no greedy action sees."""
        return heading[..., :2] @ self.directions


class Dueling(nn.Module):
    """Dueling action values (Wang et al. 2016) from (A(s, ·), V(s)), the last entry being V:
    Q(s, a) = V(s) + A(s, a) - mean_a A(s, a). The greedy action is A's; V carries the state's
    value, which TD targets need. No parameters."""

    def forward(self, x: th.Tensor) -> th.Tensor:
        advantage, value = x[..., :-1], x[..., -1:]
        return value + advantage - advantage.mean(-1, keepdim=True)

    @staticmethod
    def up_to_a_constant(x: th.Tensor) -> th.Tensor:
        """The advantages: the action values less the state's V - mean A, which no greedy action sees."""
        return x[..., :-1]


class MultiHeadQNetwork(QNetwork):
    """Q-values (batch, n_agents, n_actions): a shared ``trunk`` MLP over the joint observation and
    one head per agent in ``heads`` (a linear layer, or a small MLP when ``head_arch`` is given).

    With ``heading=True`` each head outputs a 2-D heading instead of 8 values and a fixed
    :class:`Heading` layer turns it into the 8 move values (MOP-BS actions are directions). A
    policy is then a heading field: 2 outputs per head instead of 8, and greedy homing on a point,
    the relay-chain plan, is exactly a linear head.

    With ``dueling=True`` each head has one more output, a state value V(s): plain heads become
    :class:`Dueling` (V + A - mean A), heading heads V + u_a . h. Greedy actions do not depend on
    V, so for the EA it is a neutral extra output; for TD it is where the state's value goes.

    With ``decentralized=True`` the observation is the agents' own observations side by side
    (a domain's ``obs_size`` each, as VMAS gives them): the trunk runs on each agent's alone, with
    one set of weights, and head i reads agent i's latent only, as MAPPO's and QMIX's actors do.
    """

    action_space: spaces.MultiDiscrete

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.MultiDiscrete,
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        net_arch: list[int] | None = None,
        head_arch: list[int] | None = None,
        heading: bool = False,
        dueling: bool = False,
        decentralized: bool = False,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
    ) -> None:
        # QNetwork.__init__ builds one head over action_space.n, which MultiDiscrete lacks: skip it.
        BasePolicy.__init__(
            self,
            observation_space,
            action_space,
            features_extractor=features_extractor,
            normalize_images=normalize_images,
        )
        for name, flag in (("heading", heading), ("dueling", dueling), ("decentralized", decentralized)):
            if not isinstance(flag, bool):
                raise TypeError(f"{name}={flag!r} is invalid: expected true or false")
        self.n_agents, self.n_actions = self._agents_and_actions(action_space, heading)
        self.net_arch = net_arch if net_arch is not None else [64, 64]
        self.head_arch = head_arch or []
        self.heading = heading
        self.dueling = dueling
        self.decentralized = decentralized
        self.activation_fn = activation_fn
        self.features_dim = features_dim
        if decentralized and features_dim % self.n_agents:
            raise ValueError(
                f"decentralized=True needs the {self.n_agents} agents' observations side by side, got "
                f"{features_dim} features"
            )
        width = features_dim // self.n_agents if decentralized else features_dim  # what the trunk reads
        # Every trunk layer, the last included, is followed by its activation.
        self.trunk = nn.Sequential(*create_mlp(width, -1, self.net_arch, activation_fn))
        latent = self.net_arch[-1] if self.net_arch else width
        self.heads = nn.ModuleList(self._make_head(latent) for _ in range(self.n_agents))

    @staticmethod
    def _agents_and_actions(action_space: spaces.Space, heading: bool) -> tuple[int, int]:
        """(agents, actions per agent) of the joint action space, refused where it does not fit."""
        n_agents, n_actions = _check_action_space(action_space)
        if heading and n_actions != 8:
            raise ValueError(f"heading=True needs the 8 MOP-BS move actions, got {n_actions} actions")
        return n_agents, n_actions

    def _make_head(self, latent: int) -> nn.Sequential:
        out = (2 if self.heading else self.n_actions) + self.dueling
        last = [Heading(value=self.dueling)] if self.heading else [Dueling()] if self.dueling else []
        return nn.Sequential(*create_mlp(latent, out, self.head_arch, self.activation_fn), *last)

    def latent(self, obs: th.Tensor) -> th.Tensor:
        """The trunk's output (batch, latent), or (batch, n_agents, latent) decentralized."""
        features = self.extract_features(obs, self.features_extractor)
        if self.decentralized:
            features = features.view(*features.shape[:-1], self.n_agents, -1)
        return self.trunk(features)

    def head_values(self, latent: th.Tensor) -> th.Tensor:
        """(batch, n_agents, n_actions) from the trunk's output."""
        if self.decentralized:
            return th.stack([head(latent[..., i, :]) for i, head in enumerate(self.heads)], dim=-2)
        return th.stack([head(latent) for head in self.heads], dim=-2)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return self.head_values(self.latent(obs))

    def _predict(self, observation: th.Tensor, deterministic: bool = True) -> th.Tensor:
        return self(observation).argmax(dim=-1)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            head_arch=self.head_arch,
            heading=self.heading,
            dueling=self.dueling,
            decentralized=self.decentralized,
        )
        return data


class MultiHeadDQNPolicy(DQNPolicy):
    """DQN policy over :class:`MultiHeadQNetwork`. With ``train_trunk=False`` (the paper) the
    optimizer holds only the heads' parameters, so RL never changes the evolved trunk."""

    q_net: MultiHeadQNetwork
    q_net_target: MultiHeadQNetwork

    def __init__(
        self,
        *args: Any,
        head_arch: list[int] | None = None,
        heading: bool = False,
        dueling: bool = False,
        decentralized: bool = False,
        train_trunk: bool = False,
        **kwargs: Any,
    ) -> None:
        self.head_arch = head_arch
        self.heading = heading
        self.dueling = dueling
        self.decentralized = decentralized
        self.train_trunk = train_trunk
        super().__init__(*args, **kwargs)

    def make_q_net(self) -> MultiHeadQNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MultiHeadQNetwork(
            head_arch=self.head_arch, heading=self.heading, dueling=self.dueling,
            decentralized=self.decentralized, **net_args,
        ).to(self.device)  # fmt: skip

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        if not self.train_trunk:
            self.optimizer = self.optimizer_class(  # type: ignore[call-arg]
                self.q_net.heads.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
            )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            head_arch=self.head_arch, heading=self.heading, dueling=self.dueling,
            decentralized=self.decentralized, train_trunk=self.train_trunk,
        )  # fmt: skip
        return data


MlpPolicy = MultiHeadDQNPolicy
