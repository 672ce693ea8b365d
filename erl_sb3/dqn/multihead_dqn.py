"""MultiHeadDQN: SB3 DQN with one Q-head per agent, trained per head on per-agent rewards."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from erl_sb3.dqn.buffers import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples
from erl_sb3.dqn.policies import MultiHeadDQNPolicy, MultiHeadQNetwork

LOSSES = {"mse": F.mse_loss, "huber": F.smooth_l1_loss}


class _AdmitMultiDiscrete(OffPolicyAlgorithm):
    """Sits between DQN and OffPolicyAlgorithm in the MRO: DQN's constructor hard-codes
    ``supported_action_spaces=(Discrete,)``, and this widens exactly that one argument."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["supported_action_spaces"] = (spaces.MultiDiscrete,)
        super().__init__(*args, **kwargs)


class MultiHeadDQN(DQN, _AdmitMultiDiscrete):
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
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MultiHeadDQNPolicy}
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
        gamma: float = 0.99,
        target_update_interval: int = 1000,
        replay_buffer_class: type[MultiAgentReplayBuffer] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        if loss not in LOSSES:
            raise ValueError(f"loss={loss!r} is not supported: use one of {sorted(LOSSES)}")
        self.loss = loss
        self.double_q = double_q
        if replay_ratio is not None and not (
            isinstance(replay_ratio, int | float) and 0 < replay_ratio < float("inf")
        ):
            raise ValueError(f"replay_ratio={replay_ratio!r} is invalid: expected None or a number > 0")
        self.replay_ratio = replay_ratio
        policy_kwargs = dict(policy_kwargs or {})
        in_kwargs = policy_kwargs.get("train_trunk")
        if train_trunk is not None and in_kwargs is not None and train_trunk != in_kwargs:
            raise ValueError(
                f"train_trunk={train_trunk} and policy_kwargs['train_trunk']={in_kwargs} disagree: give one"
            )
        policy_kwargs["train_trunk"] = bool(train_trunk if train_trunk is not None else in_kwargs)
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

    def _setup_model(self) -> None:
        if self.replay_buffer_class is MultiAgentReplayBuffer and "seed" not in self.replay_buffer_kwargs:
            self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "seed": self.seed}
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

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """``gradient_steps`` per-head TD updates on batches from the replay buffer."""
        if getattr(self, "_logger", None) is None:
            self.set_logger(Logger(folder=None, output_formats=[]))
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        params = list(self.policy.parameters() if self.train_trunk else self.q_net.heads.parameters())
        losses = []
        for _ in range(gradient_steps):
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            loss = self.head_losses(data).sum()
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(params, self.max_grad_norm)
            self.policy.optimizer.step()
            self._n_updates += 1
            if self._n_updates % self.target_update_interval == 0:
                polyak_update(self.q_net.parameters(), self.q_net_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if losses:
            self.logger.record("train/loss", float(np.mean(losses)))
        self.last_loss = float(np.mean(losses)) if losses else float("nan")

    def td_targets(self, data: MultiAgentReplayBufferSamples) -> th.Tensor:
        """(B, N) r_i + gamma (1 - done_i) max_a Q_target,i(s', a); with ``double_q`` (double DQN)
        the target network values the online network's greedy action instead of its own."""
        with th.no_grad():
            target_q = self.q_net_target(data.next_observations)  # (B, N, A)
            if self.double_q:
                best = self.q_net(data.next_observations).argmax(-1, keepdim=True)
                next_q = target_q.gather(-1, best).squeeze(-1)
            else:
                next_q = target_q.amax(-1)
            return data.rewards + (1.0 - data.dones) * self.gamma * next_q

    def head_losses(self, data: MultiAgentReplayBufferSamples) -> th.Tensor:
        """(N,) each head's TD loss, averaged over the rows where its agent was alive at s."""
        target = self.td_targets(data)
        with th.set_grad_enabled(self.train_trunk):
            latent = self.q_net.latent(data.observations)
        q = self.q_net.head_values(latent)
        q_taken = th.gather(q, -1, data.actions.long().unsqueeze(-1)).squeeze(-1)  # (B, N)
        per_row = LOSSES[self.loss](q_taken, target, reduction="none") * data.alive
        return per_row.sum(0) / data.alive.sum(0).clamp_min(1.0)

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
    def parameters_to_vector(self) -> th.Tensor:
        """The online Q-network's parameters as one flat vector (a copy)."""
        return th.nn.utils.parameters_to_vector(self.q_net.parameters()).detach().clone()

    def vector_to_parameters(self, vector: th.Tensor) -> None:
        """Load a flat vector into the online Q-network, resync the target and reset the optimizer."""
        vector = th.as_tensor(vector, device=self.device, dtype=th.float32)
        expected = sum(p.numel() for p in self.q_net.parameters())
        if vector.shape != (expected,):
            raise ValueError(f"parameter vector has shape {tuple(vector.shape)}, expected ({expected},)")
        params = list(self.q_net.parameters())
        with th.no_grad():  # copy, not th.nn.utils.vector_to_parameters: that aliases the caller's tensor
            for param, chunk in zip(params, vector.split([p.numel() for p in params]), strict=True):
                param.copy_(chunk.view_as(param))
        self.q_net_target.load_state_dict(self.q_net.state_dict())
        self.policy.optimizer.state.clear()
