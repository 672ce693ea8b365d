"""PettingZoo ParallelEnv over the same core, through :class:`MOPBSEnv` (one implementation)."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from erl_sb3.domains.mopbs.envs.mopbs_env import MOPBSEnv


class MOPBSParallelEnv(ParallelEnv):
    """Agents ``auv_0`` ... ``auv_{N-1}``; each observes the joint observation (its own copy) and
    gets its own reward; ``state()`` is the joint observation too (``state_space``). A lost
    (disconnected) agent is terminated and leaves ``agents``; its action is then ignored. Takes the
    same arguments as :class:`MOPBSEnv`, ``render_mode`` ``"human"`` or ``"rgb_array"`` included."""

    metadata = {"render_modes": MOPBSEnv.metadata["render_modes"], "name": "mopbs_v0", "render_fps": 10}

    def __init__(self, **kwargs: Any) -> None:
        self.env = MOPBSEnv(**kwargs)
        self.render_mode = self.env.render_mode
        self.possible_agents = [f"auv_{i}" for i in range(self.env.scenario.n_agents)]
        self.agents: list[str] = []
        self.state_space = self.env.observation_space
        self._obs: np.ndarray | None = None

    def state(self) -> np.ndarray:
        """The global state: the joint observation (every agent's position, alive flag, ...)."""
        if self._obs is None:
            raise RuntimeError("call reset() before state()")
        return self._obs.copy()

    @functools.cache  # noqa: B019 - one space per agent name, as PettingZoo expects
    def observation_space(self, agent: str) -> spaces.Box:
        return self.env.observation_space

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Space:
        """``Discrete(8)``, or with ``actions: heading`` the heading angle, ``Box(-pi, pi, (1,))``."""
        return self.env.sim.action_space(0)

    def reset(self, seed: int | None = None, options: dict | None = None):
        self._obs, _ = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return {a: self._obs.copy() for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]):
        # A dead agent does not move, so its slot takes any action (0); a heading comes as (1,).
        joint = np.array([np.asarray(actions.get(a, 0)).reshape(()) for a in self.possible_agents])
        self._obs, _, terminated, truncated, info = self.env.step(joint)
        live = self.agents
        rewards = {a: float(info["agent_rewards"][self.possible_agents.index(a)]) for a in live}
        terms = {a: bool(terminated or not info["alive"][self.possible_agents.index(a)]) for a in live}
        truncs = {a: bool(truncated) for a in live}
        infos = {a: {k: v for k, v in info.items() if k not in ("agent_rewards",)} for a in live}
        observations = {a: self._obs.copy() for a in live}
        self.agents = [a for a in live if not (terms[a] or truncs[a])]
        return observations, rewards, terms, truncs, infos

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()


def parallel_env(**kwargs: Any) -> MOPBSParallelEnv:
    """PettingZoo-style constructor: ``parallel_env(scenario="paper", reward="l2")``."""
    return MOPBSParallelEnv(**kwargs)
