"""MultiHeadTD3: SB3 TD3 with one actor head per agent on a shared trunk and per-agent critics."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update

from erl_sb3.dqn.buffers import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples
from erl_sb3.dqn.multihead_dqn import SETTING_RULES, MultiAgentOffPolicy, MultiHeadDQN
from erl_sb3.dqn.td import copy_into
from erl_sb3.td3 import fused
from erl_sb3.td3.policies import MultiHeadActor, MultiHeadCritic, MultiHeadTD3Policy, per_value, wrap


def _nonnegative(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v >= 0


#: What each setting MultiHeadTD3 checks accepts, and the words for it: at construction, where a
#: saved file sets them (:func:`~erl_sb3.dqn.weights.load_policy`), and on the train config's
#: ``td3`` keys of the same names (:data:`erl_sb3.runs.TD3_RULES`).
TD3_SETTING_RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "loss": SETTING_RULES["loss"],
    "replay_ratio": SETTING_RULES["replay_ratio"],
    "policy_delay": (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1, "an integer >= 1"),
    "target_policy_noise": (_nonnegative, "a number >= 0"),
    "target_noise_clip": (_nonnegative, "a number >= 0"),
}


class MultiHeadTD3(MultiAgentOffPolicy, TD3):
    """TD3 over one heading angle per agent, ``Box(-pi, pi, (N,))``, or with
    ``policy_kwargs={"action_size": d}`` over a box of d values per agent, ``Box(-u, u, (N * d,))``
    (VMAS's forces): MERL's original learner (ShawK91/MERL's ``-algo TD3``), the continuous
    sibling of :class:`~erl_sb3.dqn.MultiHeadDQN`.

    Differences from SB3's TD3, each at the narrowest point:

    * The actor (:class:`~erl_sb3.td3.policies.MultiHeadActor`) is a shared trunk with one 2-D
      heading head per agent, action atan2(h) / pi: the network the EA evolves.
    * Per-agent critics (:class:`~erl_sb3.td3.policies.MultiHeadCritic`): Q_i(s, a) on the
      joint action for every agent i, with clipped double-Q targets
      ``r_i + gamma (1 - done_i) min_k Q_target,k,i(s', wrap(actor_target(s') + noise))``,
      each agent's loss averaged over the rows where it was alive at s, the agents' losses summed.
      Target-policy noise wraps around the circle instead of being clipped at +-pi; a box's
      noisy actions are clipped at its bound, as TD3's are.
    * Each actor head ascends its own agent's value in its own action, the others' actions held
      (MADDPG's rule): head i follows dQ_i / da_i, nothing else.
    * ``train_trunk=False`` (default, the paper): the actor's optimizer holds only its heads; the
      critics train whole. ``replay_ratio`` as for MultiHeadDQN; ``loss`` ``mse`` (TD3's) or ``huber``.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MultiHeadTD3Policy}
    setting_rules = TD3_SETTING_RULES
    policy: MultiHeadTD3Policy
    actor: MultiHeadActor
    actor_target: MultiHeadActor
    critic: MultiHeadCritic
    critic_target: MultiHeadCritic
    replay_buffer: MultiAgentReplayBuffer

    def __init__(
        self,
        policy: str | type[MultiHeadTD3Policy],
        env: Any,
        *args: Any,
        train_trunk: bool | None = None,
        loss: str = "mse",
        replay_ratio: float | None = None,
        replay_buffer_class: type[MultiAgentReplayBuffer] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        policy_delay: int = 2,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.5,
        **kwargs: Any,
    ) -> None:
        self.loss, self.replay_ratio = loss, replay_ratio
        self.policy_delay, self.target_policy_noise, self.target_noise_clip = (
            policy_delay, target_policy_noise, target_noise_clip,
        )  # fmt: skip
        self.check_settings()
        policy_kwargs = self.with_train_trunk(train_trunk, policy_kwargs)
        super().__init__(
            policy, env, *args, replay_buffer_class=replay_buffer_class or MultiAgentReplayBuffer,
            policy_kwargs=policy_kwargs, policy_delay=policy_delay, target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip, **kwargs,
        )  # fmt: skip

    @property
    def population_net(self) -> MultiHeadActor:
        """The actor: the EA's members are its flat vectors."""
        return self.actor

    @property
    def action_bound(self) -> float:
        """The bound of an action's values: pi for headings, a box's u."""
        return float(self.action_space.high[0])

    def greedy_actions(self, obs: th.Tensor) -> th.Tensor:
        """The actor's joint actions in the domain's units, angles in radians or a box's values
        (TD3's actor stands for the argmax of its critic)."""
        with th.no_grad():
            return self.actor(obs) * self.action_bound

    def action_values(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The first critic's Q_i (n, B, N) of each whole joint action (n, B, N * width), in the
        domain's units."""
        n, b, width = actions.shape
        with th.no_grad():
            q = self.critic.q1_forward(obs.repeat(n, 1), self.buffer_actions(actions).reshape(n * b, width))
            return q.view(n, b, -1)

    def buffer_actions(self, actions: th.Tensor) -> th.Tensor:
        """Actions in the domain's units scaled to [-1, 1], as SB3 stores a ``Box``'s actions."""
        return actions / self.action_bound

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """``gradient_steps`` per-agent TD3 updates on batches from the replay buffer."""
        self._ensure_logger()
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        if fused.applies(self):
            td = fused.FusedTD3(self)
            critic_losses, actor_losses = td.train(gradient_steps, batch_size)
            td.write_back()
        else:
            critic_losses, actor_losses = self.autograd_steps(gradient_steps, batch_size)
        self.last_loss = float(th.stack(critic_losses).double().mean()) if critic_losses else float("nan")
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", float(th.stack(actor_losses).double().mean()))
        if critic_losses:
            self.logger.record("train/critic_loss", self.last_loss)

    def autograd_steps(self, gradient_steps: int, batch_size: int) -> tuple[list[th.Tensor], list[th.Tensor]]:
        """``gradient_steps`` TD3 steps through autograd and the modules' optimizers (the step for
        networks the written-out one does not cover, and its reference): (critic losses, actor losses)."""
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            weights = MultiHeadDQN.td_weights(data)
            critic_loss = self.critic_losses(data, weights).sum()
            critic_losses.append(critic_loss.detach())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            if self._n_updates % self.policy_delay == 0:
                actor_loss = self.actor_losses(data, weights).sum()
                actor_losses.append(actor_loss.detach())
                self.actor.optimizer.zero_grad()
                actor_loss.backward()
                self.actor.optimizer.step()
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
        return critic_losses, actor_losses

    def td_targets(self, data: MultiAgentReplayBufferSamples) -> th.Tensor:
        """(B, N) clipped double-Q targets with wrapped target-policy noise."""
        with th.no_grad():
            noise = th.randn_like(data.actions) * self.target_policy_noise
            next_actions = self.smoothed_actions(self.actor_target(data.next_observations), noise)
            return self.clipped_double_q(
                data, th.stack(self.critic_target(data.next_observations, next_actions))
            )

    def smoothed_actions(self, actions: th.Tensor, noise: th.Tensor) -> th.Tensor:
        """TD3's target-policy smoothing: the target actor's scaled ``actions`` plus ``noise``
        clipped at ``target_noise_clip``, wrapped around the circle (a heading is periodic), or
        for a box clipped at its bound."""
        noisy = actions + noise.clamp(-self.target_noise_clip, self.target_noise_clip)
        return wrap(noisy) if self.actor.periodic else noisy.clamp(-1.0, 1.0)

    def clipped_double_q(self, data: MultiAgentReplayBufferSamples, next_q: th.Tensor) -> th.Tensor:
        """(B, N) each agent's target from the target critics' values ``next_q`` (K, B, N) on s':
        ``r_i + gamma (1 - done_i) min_k Q_k,i``."""
        return data.rewards + (1.0 - data.dones) * self.gamma * next_q.amin(0)

    def critic_losses(self, data: MultiAgentReplayBufferSamples, weights: th.Tensor) -> th.Tensor:
        """(N,) each agent's critic loss, summed over the critics."""
        target = self.td_targets(data)
        current = self.critic(data.observations, data.actions)
        return sum(self.taken_losses(q, target, weights) for q in current)

    def actor_losses(self, data: MultiAgentReplayBufferSamples, weights: th.Tensor) -> th.Tensor:
        """(N,) each head's loss, -Q_1,i(s, a_i = actor_i(s), the others' actions held), averaged
        over the rows where agent i was alive: one critic pass over N copies of the batch."""
        obs = data.observations
        with th.set_grad_enabled(self.train_trunk):
            latent = self.actor.latent(obs)
        actions = self.actor.scaled_actions(latent)  # (B, N * width)
        b, n = actions.shape[0], self.actor.n_agents
        own = per_value(th.eye(n, dtype=th.bool, device=actions.device), actions.shape[1])[:, None, :]
        # (N, 1, N * width): copy i varies agent i's values
        mixed = th.where(own, actions[None], actions.detach()[None]).reshape(n * b, -1)
        q = self.critic.q1_forward(obs.repeat(n, 1), mixed).view(n, b, n)
        q_own = q.diagonal(dim1=0, dim2=2)  # (B, N): copy i's value for agent i
        return -(q_own * weights).sum(0)

    # --- parameter vectors for the EA -----------------------------------------------------------
    def vector_to_parameters(self, vector: th.Tensor) -> None:
        """Load a flat vector into the actor, resync its target and reset its optimizer; the
        critics keep what they learnt."""
        vector = self.check_vector(vector)
        with th.no_grad():
            copy_into(list(self.actor.parameters()), vector)
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.actor.optimizer.state.clear()
