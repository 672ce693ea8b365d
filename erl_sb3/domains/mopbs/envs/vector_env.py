"""A native Gymnasium ``VectorEnv`` over the batched core: B episodes in one batched step.

``gymnasium.make_vec("erl_sb3/MOPBS-v0", num_envs=B, vectorization_mode="vector_entry_point")``
builds it. Sub-env i behaves exactly like ``MOPBSEnv`` reset with ``seed + i`` (as
``SyncVectorEnv`` seeds it), so both give the same episodes step for step; the rules run once, in
:class:`~erl_sb3.domains.mopbs.core.MOPBSSimulator`, for all B at a time. Each episode keeps its own clock
(``MOPBSState.t`` is a (B,) tensor here), so an ended episode restarts on its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from erl_sb3.config import check_integer
from erl_sb3.domains.mopbs.core import MOPBSSimulator, MOPBSState
from erl_sb3.domains.mopbs.envs.mopbs_env import INFO_KEYS, new_episode, observation_space, step_info
from erl_sb3.domains.mopbs.scenario import Scenario, make_scenario
from erl_sb3.rewards.registry import RewardSpec, make_reward


class MOPBSVectorEnv(VectorEnv):
    """``num_envs`` MOP-BS episodes stepped together; the same spaces, rewards and infos as
    ``MOPBSEnv``, batched. Infos are Gymnasium's vector form: ``info[key]`` (B, ...) arrays with a
    ``info["_" + key]`` mask of the rows that hold one.

    ``autoreset_mode``: ``NEXT_STEP`` (Gymnasium's default: the step after an episode ends resets
    it, ignoring its action, with reward 0) or ``SAME_STEP`` (the ending step already returns the
    new episode's observation; the last one is in ``info["final_obs"]``, masked by
    ``info["_final_obs"]``: what SB3's VecEnv needs).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Path | dict[str, Any] | Scenario = "paper",
        reward: RewardSpec = None,
        device: str | torch.device = "cpu",
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ) -> None:
        check_integer("num_envs", num_envs, 1)
        mode = AutoresetMode(autoreset_mode)
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode=Disabled is not supported: use NextStep or SameStep")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.num_envs = num_envs
        self.scenario = make_scenario(scenario)
        self.sim = MOPBSSimulator(self.scenario, device=device)
        self.reward_fn = make_reward(reward)
        self.single_observation_space = observation_space(self.scenario)
        self.single_action_space = self.sim.action_space(self.scenario.n_agents)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.state: MOPBSState | None = None
        self._rngs: list[np.random.Generator] = []
        self._task_seed = torch.Generator()
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Start every episode; sub-env i is seeded with ``seed + i`` (or ``seed[i]``); without a
        seed it goes on with its own random stream, as a single env's ``reset()`` does."""
        if seed is None or isinstance(seed, int):
            seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset got {len(seeds)} seeds for num_envs={self.num_envs}")
        old = self._rngs or [None] * self.num_envs
        self._rngs = [
            seeding.np_random(s)[0] if s is not None or r is None else r
            for s, r in zip(seeds, old, strict=True)
        ]
        self.state = self._fresh(np.arange(self.num_envs))
        self._autoreset[:] = False
        return self._observe(self.state), {}

    def step(self, actions: np.ndarray):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        a = self.sim.as_actions(actions, (self.num_envs, self.scenario.n_agents))
        prev = self.state
        state = self.sim.step(prev, a)
        agent_rewards = self.reward_fn(self.sim, prev, a, state)
        reward = self.reward_fn.team_reward(self.sim, prev, state, agent_rewards).cpu().numpy()
        terminated = self.sim.terminated(state).cpu().numpy()
        truncated = self.sim.truncated(state).cpu().numpy() & ~terminated
        info = self._info(prev, state, agent_rewards)
        restart = self._autoreset  # NEXT_STEP: the rows that ended on the previous step
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP:
            restart = terminated | truncated
            info["final_obs"], info["_final_obs"] = self._observe(state), restart.copy()
        elif restart.any():  # those rows start over and report what a reset reports
            reward[restart], terminated[restart], truncated[restart] = 0.0, False, False
            for key in INFO_KEYS:
                info[f"_{key}"] = ~restart
        if restart.any():
            state = self._merge(state, restart)
        self.state = state
        self._autoreset = terminated | truncated
        return self._observe(state), reward.astype(np.float64), terminated, truncated, info

    def _fresh(self, rows: np.ndarray) -> MOPBSState:
        """New episodes for ``rows``, each drawn as ``MOPBSEnv.reset`` draws it from its own RNG."""
        if self.scenario.random_tasks is None:
            fresh = self.sim.reset(len(rows))
        else:
            # One draw per sub-env from its own RNG: the same task positions as a single env's.
            parts = [new_episode(self.sim, self._rngs[i], self._task_seed) for i in rows]
            fresh = MOPBSState(*(torch.cat([getattr(p, f) for p in parts]) for f in ("pos", "alive", "done_tasks", "tasks")), 0)  # fmt: skip
        return fresh._replace(t=torch.zeros(len(rows), dtype=torch.long, device=self.sim.device))

    def _merge(self, state: MOPBSState, rows: np.ndarray) -> MOPBSState:
        """``state`` with the ``rows`` (a (B,) mask) replaced by new episodes."""
        index = torch.as_tensor(np.flatnonzero(rows), device=self.sim.device)
        fresh = self._fresh(np.flatnonzero(rows))
        return MOPBSState(
            *(getattr(state, f).index_copy(0, index, getattr(fresh, f)) for f in MOPBSState._fields)
        )

    def _observe(self, state: MOPBSState) -> np.ndarray:
        return self.sim.observe(state).cpu().numpy()

    def _info(self, prev: MOPBSState, state: MOPBSState, agent_rewards: torch.Tensor) -> dict[str, Any]:
        mask = np.ones(self.num_envs, dtype=bool)
        return {**step_info(self.sim, prev, state, agent_rewards), **{f"_{k}": mask for k in INFO_KEYS}}
