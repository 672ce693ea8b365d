"""MultiHeadDQN: SB3 DQN with one Q-head per agent, trained per head on per-agent rewards."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from torch.nn import functional as F

from erl_sb3.dqn.buffers import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples
from erl_sb3.dqn.policies import MultiHeadDQNPolicy, MultiHeadQNetwork
from erl_sb3.dqn.td import copy_into, train_steps, valid_compile

LOSSES = {"mse": F.mse_loss, "huber": F.smooth_l1_loss}


def _ratio(v: Any) -> bool:
    return v is None or (isinstance(v, int | float) and not isinstance(v, bool) and 0 < v < float("inf"))


#: What each TD setting that MultiHeadDQN adds to DQN accepts, and the words for it: checked at
#: construction, where a saved file sets them, and on the train config's ``dqn`` keys of the same
#: names (:data:`erl_sb3.runs.DQN_RULES`).
SETTING_RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "loss": (lambda v: v in LOSSES, f"one of {sorted(LOSSES)}"),
    "double_q": (lambda v: isinstance(v, bool), "True or False"),
    "replay_ratio": (_ratio, "None or a number > 0"),
    "compile": (valid_compile, "True, False or 'auto'"),
}
#: Each loss's derivative in q at q - target = d (``smooth_l1_loss``'s beta is 1).
LOSS_GRADIENTS = {"mse": lambda d: 2.0 * d, "huber": lambda d: d.clamp(-1.0, 1.0)}


class MultiAgentOffPolicy(OffPolicyAlgorithm):
    """What :class:`MultiHeadDQN` and :class:`~erl_sb3.td3.MultiHeadTD3` share as MERL's learners:
    a replay buffer seeded by the model's seed, ``replay_ratio`` turned into gradient steps, and
    the network whose flat vector the EA evolves (:attr:`population_net`)."""

    replay_ratio: float | None
    replay_buffer: MultiAgentReplayBuffer
    loss: str
    #: What each setting the class adds accepts, and the words for it (:meth:`check_settings`).
    setting_rules: ClassVar[dict[str, tuple[Callable[[Any], bool], str]]] = {}

    def check_settings(self) -> None:
        """Raise ValueError, naming the value, unless the settings in :attr:`setting_rules` are
        valid: at construction, and where a saved file set them (:func:`~erl_sb3.dqn.weights.load_policy`)."""
        for key, (ok, valid) in self.setting_rules.items():
            if not ok(value := getattr(self, key)):
                raise ValueError(f"{key}={value!r} is invalid: expected {valid}")

    @staticmethod
    def with_train_trunk(train_trunk: bool | None, policy_kwargs: dict[str, Any] | None) -> dict[str, Any]:
        """``policy_kwargs`` with ``train_trunk`` set: given as an argument or in ``policy_kwargs``
        (SB3's place for policy options), not both differently; False where neither gives it."""
        policy_kwargs = dict(policy_kwargs or {})
        in_kwargs = policy_kwargs.get("train_trunk")
        if train_trunk is not None and in_kwargs is not None and train_trunk != in_kwargs:
            raise ValueError(
                f"train_trunk={train_trunk} and policy_kwargs['train_trunk']={in_kwargs} disagree: give one"
            )
        policy_kwargs["train_trunk"] = bool(train_trunk if train_trunk is not None else in_kwargs)
        return policy_kwargs

    def _ensure_logger(self) -> None:
        """A silent logger where none was set: MERL calls ``train`` without ``learn``."""
        if getattr(self, "_logger", None) is None:
            self.set_logger(Logger(folder=None, output_formats=[]))

    @property
    def population_net(self) -> th.nn.Module:
        """The network every EA member is a flat vector of (its :meth:`parameters_to_vector`)."""
        raise NotImplementedError

    def greedy_actions(self, obs: th.Tensor) -> th.Tensor:
        """(B, N) the learner's own greedy joint actions on ``obs``, as the env takes them (the
        critic-guided variations' targets)."""
        raise NotImplementedError

    def action_values(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """(n, B, N) each agent's value, by the learner's critic, of ``n`` joint actions ``actions``
        (n, B, N) on the states ``obs`` (B, obs_dim), actions as the env takes them."""
        raise NotImplementedError

    def buffer_actions(self, actions: th.Tensor) -> th.Tensor:
        """Actions as the env takes them, as the replay buffer stores them (SB3's convention)."""
        return actions

    def taken_losses(
        self, q_taken: th.Tensor, target: th.Tensor, weights: th.Tensor, batch_dim: int = -2
    ) -> th.Tensor:
        """(..., N) each head's TD loss (``loss``: mse or huber) from the values of the actions taken, ``q_taken`` (..., B, N),
        and the rows' :meth:`~erl_sb3.dqn.MultiHeadDQN.td_weights` (``batch_dim=-1``: all three (..., N, B))."""
        return (LOSSES[self.loss](q_taken, target, reduction="none") * weights).sum(batch_dim)

    def taken_loss_gradient(self, q_taken: th.Tensor, target: th.Tensor, weights: th.Tensor) -> th.Tensor:
        """(..., B, N) the gradient of :meth:`taken_losses`, summed over the heads, in ``q_taken``:
        written out, for the steps without autograd (:mod:`erl_sb3.dqn.td`, :mod:`erl_sb3.td3.fused`)."""
        return LOSS_GRADIENTS[self.loss](q_taken - target) * weights

    def _setup_model(self) -> None:
        if self.replay_buffer_class is MultiAgentReplayBuffer:
            own = {"seed": self.seed, "action_size": self.policy_kwargs.get("action_size")}  # a box's width
            self.replay_buffer_kwargs = {**own, **self.replay_buffer_kwargs}
        super()._setup_model()

    @property
    def train_trunk(self) -> bool:
        return self.policy.train_trunk

    def steps_for(self, new_transitions: int) -> int:
        """Gradient steps to take after ``new_transitions`` arrived: ``replay_ratio`` per transition
        (rounded), or ``gradient_steps`` when no ratio is set."""
        if self.replay_ratio is None:
            return self.gradient_steps
        return round(self.replay_ratio * new_transitions)

    def parameters_to_vector(self) -> th.Tensor:
        """The evolved network's parameters as one flat vector (a copy)."""
        return th.nn.utils.parameters_to_vector(self.population_net.parameters()).detach().clone()

    def check_vector(self, vector: th.Tensor) -> th.Tensor:
        """``vector`` as float32 on the model's device, refused unless it fits the evolved network."""
        vector = th.as_tensor(vector, device=self.device, dtype=th.float32)
        expected = sum(p.numel() for p in self.population_net.parameters())
        if vector.shape != (expected,):
            raise ValueError(f"parameter vector has shape {tuple(vector.shape)}, expected ({expected},)")
        return vector


class _AdmitMultiDiscrete(OffPolicyAlgorithm):
    """Sits between DQN and OffPolicyAlgorithm in the MRO: DQN's constructor hard-codes
    ``supported_action_spaces=(Discrete,)``, and this widens exactly that one argument."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["supported_action_spaces"] = (spaces.MultiDiscrete,)
        super().__init__(*args, **kwargs)


class MultiHeadDQN(MultiAgentOffPolicy, DQN, _AdmitMultiDiscrete):
    """DQN over a ``MultiDiscrete([A] * N)`` joint action with a shared trunk and N heads.

    Differences from SB3's DQN, each at the narrowest point:

    * ``MultiDiscrete`` actions: DQN's constructor hard-codes ``Discrete`` as the only supported
      action space, so the space check is widened here (the policy and buffer handle the rest).
    * Per-head TD loss: for agent i, ``r_i + gamma (1 - done_i) max_a Q_target,i(s', a)`` (with
      ``double_q``, ``Q_target,i(s', argmax_a Q_i(s', a))``),
      averaged over the rows where agent i was alive at s; heads' losses are summed, so each head
      gets exactly its own gradient. ``loss="mse"`` (the paper) or ``"huber"``.
    * ``train_trunk=False`` (default, the paper): only the heads are optimized. It may be given
      as an argument or in ``policy_kwargs`` (SB3's place for policy options), not both differently.
    * ``target_update_interval`` counts gradient steps, not env steps, so :meth:`train` called
      directly (as MERL does, with no env interaction) still updates the target network.
    * Per-agent epsilon-greedy exploration: each agent's action is replaced by a random one with
      probability ``exploration_rate``, independently.
    * ``replay_ratio``: where data arrives from outside (MERL injects the EA's rollouts), the
      gradient steps per new transition; :meth:`steps_for` turns a count of new transitions into
      gradient steps. None keeps the fixed ``gradient_steps``.
    * ``compile=True``: where only linear heads train, under Adam, :meth:`train` runs its steps in
      compiled blocks (:func:`~erl_sb3.dqn.td._linear_block`): about 1.8x faster on CPU, after
      about 7 s of compiling per process (about 1 s with inductor's cache warm); the same updates to
      float rounding. ``"auto"`` (the train config's ``dqn.compile``) compiles once the model
      has taken :data:`~erl_sb3.dqn.td.COMPILE_AFTER` steps, where it pays. Off by default, as
      ``torch.compile`` is in PyTorch.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MultiHeadDQNPolicy}
    setting_rules = SETTING_RULES
    policy: MultiHeadDQNPolicy
    q_net: MultiHeadQNetwork
    q_net_target: MultiHeadQNetwork
    replay_buffer: MultiAgentReplayBuffer

    def __init__(
        self,
        policy: str | type[MultiHeadDQNPolicy],
        env: Any,
        *args: Any,
        train_trunk: bool | None = None,
        loss: str = "mse",
        double_q: bool = False,
        replay_ratio: float | None = None,
        compile: bool | str = False,
        gamma: float = 0.99,
        target_update_interval: int = 1000,
        replay_buffer_class: type[MultiAgentReplayBuffer] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        self.loss, self.double_q, self.replay_ratio, self.compile = loss, double_q, replay_ratio, compile
        self.check_settings()
        policy_kwargs = self.with_train_trunk(train_trunk, policy_kwargs)
        super().__init__(
            policy,
            env,
            *args,
            gamma=gamma,
            target_update_interval=target_update_interval,
            replay_buffer_class=replay_buffer_class or MultiAgentReplayBuffer,
            policy_kwargs=policy_kwargs,
            **kwargs,
        )

    @property
    def population_net(self) -> MultiHeadQNetwork:
        """The online Q-network: the EA's members are its flat vectors."""
        return self.q_net

    def greedy_actions(self, obs: th.Tensor) -> th.Tensor:
        with th.no_grad():
            return self.q_net(obs).argmax(-1)

    def action_values(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        with th.no_grad():
            q = self.q_net(obs).expand(len(actions), -1, -1, -1)  # (n, B, N, A)
            return q.gather(-1, actions.unsqueeze(-1)).squeeze(-1)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """``gradient_steps`` per-head TD updates on batches from the replay buffer, fused
        (:mod:`erl_sb3.dqn.td`): the same updates as one step at a time, in a few ops each."""
        self._ensure_logger()
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses = train_steps(self, gradient_steps, batch_size) if gradient_steps > 0 else []
        self.last_loss = float(th.stack(losses).double().mean()) if losses else float("nan")
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if losses:
            self.logger.record("train/loss", self.last_loss)

    def td_target_values(
        self, data: MultiAgentReplayBufferSamples, next_target: th.Tensor, next_online: th.Tensor | None,
        gamma: float | th.Tensor | None = None, action_dim: int = -1,
    ) -> th.Tensor:  # fmt: skip
        """(..., B, N) r_i + gamma (1 - done_i) max_a Q_target,i(s', a) from the target network's
        values on s' (..., B, N, A); with ``double_q`` the target values the online network's greedy
        action on s' (``next_online``) instead of its own. ``gamma`` defaults to ``self.gamma``; a
        stack of critics gives one per critic, (K, 1, 1). ``action_dim=-2``: the values are
        (..., N, A, B) and the data's fields (N, B), the layout of the written-out step."""
        if self.double_q:
            greedy = next_online.max(action_dim, keepdim=True).indices  # the first maximum, as argmax
            next_q = next_target.gather(action_dim, greedy).squeeze(action_dim)
        else:
            next_q = next_target.amax(action_dim)
        return data.rewards + (1.0 - data.dones) * (self.gamma if gamma is None else gamma) * next_q

    def td_losses(
        self,
        q: th.Tensor,
        target: th.Tensor,
        data: MultiAgentReplayBufferSamples,
        mask: th.Tensor | None = None,
    ) -> th.Tensor:
        """(..., N) each head's TD loss of values ``q`` (..., B, N, A) against ``target``
        (..., B, N), averaged over the rows where its agent was alive at s (and ``mask`` holds)."""
        q_taken = th.gather(q, -1, data.actions.long().expand(q.shape[:-1]).unsqueeze(-1)).squeeze(-1)
        return self.taken_losses(q_taken, target, self.td_weights(data, mask))

    @staticmethod
    def td_weights(
        data: MultiAgentReplayBufferSamples, mask: th.Tensor | None = None, batch_dim: int = -2
    ) -> th.Tensor:
        """(..., B, N) each row's weight in its head's loss: 1 / (the head's count of rows) where
        agent i was alive at s (and ``mask`` holds), else 0; a head without such rows weighs 0.
        ``batch_dim=-1``: the fields are (..., N, B)."""
        weight = data.alive if mask is None else data.alive * mask
        return weight / weight.sum(batch_dim, keepdim=True).clamp_min(1.0)

    def td_targets(self, data: MultiAgentReplayBufferSamples) -> th.Tensor:
        """(B, N) the TD targets of ``data`` from the modules (:meth:`td_target_values`)."""
        with th.no_grad():
            online = self.q_net(data.next_observations) if self.double_q else None
            return self.td_target_values(data, self.q_net_target(data.next_observations), online)

    def head_losses(self, data: MultiAgentReplayBufferSamples) -> th.Tensor:
        """(N,) each head's TD loss on ``data`` from the modules (:meth:`td_losses`)."""
        target = self.td_targets(data)
        with th.set_grad_enabled(self.train_trunk):
            latent = self.q_net.latent(data.observations)
        return self.td_losses(self.q_net.head_values(latent), target, data)

    def _on_step(self) -> None:
        """After each env step: only the exploration schedule (the target follows gradient steps)."""
        self._n_calls += 1
        self.exploration_rate = self.exploration_schedule(self._current_progress_remaining)
        self.logger.record("rollout/exploration_rate", self.exploration_rate)

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Greedy joint action; unless deterministic, each agent explores on its own."""
        action, state = self.policy.predict(observation, state, episode_start, deterministic)
        if not deterministic and self.exploration_rate > 0:
            # NumPy's global generator, as in SB3's DQN: set_random_seed(seed) seeds it.
            n_actions = int(self.action_space.nvec[0])
            explore = np.random.rand(*action.shape) < self.exploration_rate  # noqa: NPY002
            action = np.where(explore, np.random.randint(n_actions, size=action.shape), action)  # noqa: NPY002
        return action, state

    # --- parameter vectors for the EA -----------------------------------------------------------
    def vector_to_parameters(self, vector: th.Tensor) -> None:
        """Load a flat vector into the online Q-network, resync the target and reset the optimizer."""
        vector = self.check_vector(vector)
        with th.no_grad():
            copy_into(list(self.q_net.parameters()), vector)
        self.q_net_target.load_state_dict(self.q_net.state_dict())
        self.policy.optimizer.state.clear()
