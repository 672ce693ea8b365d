"""Shared-trunk, one-head-per-agent actor and per-agent critics for continuous actions.

The actor is the network the EA evolves (as :class:`~erl_sb3.dqn.policies.MultiHeadQNetwork` is
for the DQN): a shared trunk and one head per agent. For headings (``action_size=None``) each head
is a 2-D heading h whose angle atan2(h) is the agent's action. It is a heading head without the 8
moves' projection, so a random plan (an agent homing on a point:
:mod:`erl_sb3.domains.mopbs.homing`) is the same linear head in both action spaces, and the EA's
flat vectors are laid out the same way. For a box of d values per agent (``action_size=d``,
VMAS's 2-D forces) each head has d outputs squashed by tanh, as SB3's TD3 actor squashes its own.
"""

from __future__ import annotations

import math
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from erl_sb3.dqn.policies import MultiHeadQNetwork


def check_action_space(action_space: spaces.Space, action_size: int | None) -> int:
    """The number of agents of a joint continuous space: one heading angle per agent,
    ``Box(-pi, pi, (N,))``, where ``action_size`` is None, else a box of ``action_size`` values
    per agent with one symmetric bound, ``Box(-u, u, (N * action_size,))``; anything else is refused."""
    box = isinstance(action_space, spaces.Box) and len(action_space.shape) == 1
    if action_size is None:
        if not box or not bool((action_space.low == -math.pi).all() and (action_space.high == math.pi).all()):
            raise ValueError(
                f"a multi-head actor of headings needs one angle per agent, Box(-pi, pi, (N,)), got {action_space}"
            )
        return int(action_space.shape[0])
    if isinstance(action_size, bool) or not isinstance(action_size, int) or action_size < 1:
        raise ValueError(
            f"action_size={action_size!r} is invalid: expected an integer >= 1, or None for headings"
        )
    high = action_space.high if box else None
    if (
        high is None
        or action_space.shape[0] % action_size
        or not bool((high == high[0]).all() and (action_space.low == -high).all() and high[0] > 0)
        or not math.isfinite(float(high[0]))
    ):
        raise ValueError(
            f"a multi-head actor of {action_size} values per agent needs Box(-u, u, (N * {action_size},)) "
            f"with one finite bound u > 0, got {action_space}"
        )
    return int(action_space.shape[0]) // action_size


def heading_angles(heading: th.Tensor) -> th.Tensor:
    """(..., N) each agent's angle in radians from its heads' 2-D headings (..., N, 2)."""
    return th.atan2(heading[..., 1], heading[..., 0])


def per_value(per_agent: th.Tensor, width: int) -> th.Tensor:
    """``per_agent`` (..., N) spread over a joint action's ``width`` columns (..., N * d): each
    agent's entry repeated over its d values (headings: d = 1, unchanged)."""
    return per_agent.repeat_interleave(width // per_agent.shape[-1], dim=-1)


def scaled_actions(values: th.Tensor, action_size: int | None) -> th.Tensor:
    """(..., N * width) the scaled joint action in [-1, 1] from the heads' outputs (..., N, out):
    each heading's angle / pi, or a box's tanh (SB3's TD3 works in these units)."""
    if action_size is None:
        return heading_angles(values) / math.pi
    return th.tanh(values).flatten(-2)


def domain_actions(values: th.Tensor, action_size: int | None, bound: float) -> th.Tensor:
    """(..., N * width) the joint action the domain steps on, from the heads' outputs (..., N, out):
    each heading's angle in radians, or a box's tanh times its ``bound``."""
    if action_size is None:
        return heading_angles(values)  # not scaled_actions(...) * pi: the angle as atan2 rounds it
    return scaled_actions(values, action_size) * bound


def critic_inputs(features: th.Tensor, actions: th.Tensor, periodic: bool = True) -> th.Tensor:
    """A critic's input from the observation's ``features`` (..., F) and the scaled joint
    ``actions`` (..., N * width). Headings (``periodic``): the features, then every agent's cos,
    then every agent's sin of its angle (columns F + i and F + N + i are agent i's), so the values
    are continuous across the wrap at +-pi; a box's values enter as they are."""
    if not periodic:
        return th.cat([features, actions], dim=-1)
    angle = math.pi * actions
    return th.cat([features, angle.cos(), angle.sin()], dim=-1)


def wrap(action: th.Tensor) -> th.Tensor:
    """Scaled angles (in units of pi) taken back into [-1, 1): a heading is periodic."""
    return th.remainder(action + 1.0, 2.0) - 1.0


class MultiHeadActor(MultiHeadQNetwork):
    """TD3's actor over ``Box(-pi, pi, (N,))``: the shared ``trunk`` and one head per agent in
    ``heads``, each a 2-D heading (a linear layer, or a small MLP with ``head_arch``); the action
    is atan2(h) / pi in [-1, 1], the scaled action SB3's TD3 works in (``unscale_action`` gives
    the angle). With ``action_size=d``, over ``Box(-u, u, (N * d,))``: each head has d outputs
    and the action is their tanh. ``decentralized`` as for the Q-network. Its ``n_actions`` is
    the heads' outputs (2 for headings, else d).
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        net_arch: list[int] | None = None,
        head_arch: list[int] | None = None,
        decentralized: bool = False,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        action_size: int | None = None,
    ) -> None:
        self.action_size = action_size  # read by _agents_and_actions during the base's __init__
        super().__init__(
            observation_space, action_space, features_extractor, features_dim, net_arch=net_arch,
            head_arch=head_arch, heading=True, decentralized=decentralized, activation_fn=activation_fn,
            normalize_images=normalize_images,
        )  # fmt: skip

    def _agents_and_actions(self, action_space: spaces.Space, heading: bool) -> tuple[int, int]:
        return check_action_space(action_space, self.action_size), self.action_size or 2

    def _make_head(self, latent: int) -> nn.Sequential:
        return nn.Sequential(*create_mlp(latent, self.n_actions, self.head_arch, self.activation_fn))

    @property
    def periodic(self) -> bool:
        """Whether the actions are headings (angles wrap around the circle) rather than a box."""
        return self.action_size is None

    def scaled_actions(self, latent: th.Tensor) -> th.Tensor:
        """(batch, N * width) the scaled actions in [-1, 1] from the trunk's output (:func:`scaled_actions`)."""
        return scaled_actions(self.head_values(latent), self.action_size)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return self.scaled_actions(self.latent(obs))

    def _predict(self, observation: th.Tensor, deterministic: bool = True) -> th.Tensor:
        return self(observation)

    def set_training_mode(self, mode: bool) -> None:
        self.train(mode)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        for key in ("heading", "dueling"):  # fixed for an actor
            data.pop(key)
        data["action_size"] = self.action_size
        return data


class MultiHeadCritic(BaseModel):
    """``n_critics`` per-agent critics: each an MLP from the observation and the joint action to N
    values, Q_i(s, a) for every agent i (a shared trunk with one linear head per agent). Angles
    enter as (cos, sin) pairs, so the values are continuous across the wrap at +-pi; a box's
    values (``action_size=d``) enter as they are (:func:`critic_inputs`)."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        action_size: int | None = None,
    ) -> None:
        super().__init__(observation_space, action_space, features_extractor=features_extractor,
                         normalize_images=normalize_images)  # fmt: skip
        self.n_agents = check_action_space(action_space, action_size)
        self.periodic = action_size is None
        self.n_critics = n_critics
        self.share_features_extractor = share_features_extractor
        self.q_networks: list[nn.Module] = []
        inputs = 2 * self.n_agents if self.periodic else int(action_space.shape[0])
        for idx in range(n_critics):
            q_net = nn.Sequential(*create_mlp(features_dim + inputs, self.n_agents, net_arch, activation_fn))
            self.add_module(f"qf{idx}", q_net)
            self.q_networks.append(q_net)

    def _inputs(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        with th.set_grad_enabled(not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)
        return critic_inputs(features, actions, self.periodic)

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        """Each critic's (batch, N) values of the scaled joint ``actions`` (batch, N * width)."""
        x = self._inputs(obs, actions)
        return tuple(q(x) for q in self.q_networks)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The first critic's (batch, N) values, for the actor's loss."""
        return self.q_networks[0](self._inputs(obs, actions))


class MultiHeadTD3Policy(TD3Policy):
    """TD3 policy over :class:`MultiHeadActor` and :class:`MultiHeadCritic`. ``net_arch`` is the
    actor's trunk (a list) or ``dict(pi=..., qf=...)`` as in SB3; None: the paper's trunk
    [64, 64] and TD3's critic [400, 300]. With ``train_trunk=False`` (the paper) the actor's
    optimizer holds only its heads, so RL never changes the evolved trunk; the critics train whole.
    ``action_size``: None for headings, d for a box of d values per agent."""

    actor: MultiHeadActor
    actor_target: MultiHeadActor
    critic: MultiHeadCritic
    critic_target: MultiHeadCritic

    def __init__(
        self,
        *args: Any,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        head_arch: list[int] | None = None,
        decentralized: bool = False,
        train_trunk: bool = False,
        action_size: int | None = None,
        **kwargs: Any,
    ) -> None:
        self.head_arch = head_arch
        self.decentralized = decentralized
        self.train_trunk = train_trunk
        self.action_size = action_size
        if net_arch is None:
            net_arch = {"pi": [64, 64], "qf": [400, 300]}
        super().__init__(*args, net_arch=net_arch, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> MultiHeadActor:
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return MultiHeadActor(
            head_arch=self.head_arch,
            decentralized=self.decentralized,
            action_size=self.action_size,
            **actor_kwargs,
        ).to(self.device)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> MultiHeadCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return MultiHeadCritic(action_size=self.action_size, **critic_kwargs).to(self.device)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        if not self.train_trunk:
            self.actor.optimizer = self.optimizer_class(  # type: ignore[call-arg]
                self.actor.heads.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
            )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(head_arch=self.head_arch, decentralized=self.decentralized, train_trunk=self.train_trunk,
                    action_size=self.action_size)  # fmt: skip
        return data


MlpPolicy = MultiHeadTD3Policy
