"""A Gymnasium env of one episode of any domain: the spaces a :class:`~erl_sb3.dqn.MultiHeadDQN`
is built on, and the env its RL-only baseline (``algorithm=dqn``) learns on.

It steps the domain through the protocol with a batch of one. The reward is the reward plugin's
team reward (:meth:`~erl_sb3.rewards.base.RewardFunction.team_reward`: by default its per-agent
rewards summed; ``info["agent_rewards"]`` holds those, ``info["alive"]`` and
``info["prev_alive"]`` the agents that act after and before the step, as in
:class:`~erl_sb3.domains.mopbs.envs.MOPBSEnv`); the episode terminates once no agent acts and is truncated at
the domain's horizon.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from erl_sb3.domains.base import Domain
from erl_sb3.rewards import make_reward
from erl_sb3.rewards.registry import RewardSpec


class DomainEnv(gym.Env):
    """One episode of ``domain`` at a time, labelled by ``reward`` (a reward spec; None: ``none``)."""

    metadata = {"render_modes": []}

    def __init__(self, domain: Domain, reward: RewardSpec = None) -> None:
        self.domain = domain
        self.reward_fn = make_reward(reward)
        self.observation_space = spaces.Box(-np.inf, np.inf, (domain.obs_dim,), np.float32)
        self.action_space = domain.action_space(domain.n_agents)
        self.state: Any = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        generator = torch.Generator().manual_seed(int(self.np_random.integers(2**63 - 1)))
        self.state = self.domain.start(self.domain.draw(1, generator), 1)
        return self._obs(), {}

    def step(self, action: Any):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        prev = self.state
        a = self.domain.as_actions(action, (self.domain.n_agents * self.domain.action_width,)).unsqueeze(0)
        self.state = self.domain.step(prev, a)
        agent_rewards = self.reward_fn(self.domain, prev, a, self.state)
        alive = self.domain.alive(self.state)
        terminated = not bool(alive.any())
        truncated = bool(torch.as_tensor(self.domain.truncated(self.state)).all()) and not terminated
        info = {
            "agent_rewards": agent_rewards[0].to(torch.float32).cpu().numpy(),
            "alive": alive[0].cpu().numpy(),
            "prev_alive": self.domain.alive(prev)[0].cpu().numpy(),
        }
        reward = float(self.reward_fn.team_reward(self.domain, prev, self.state, agent_rewards)[0])
        return self._obs(), reward, terminated, truncated, info

    def _obs(self) -> np.ndarray:
        return self.domain.observe(self.state)[0].to(torch.float32).cpu().numpy()
