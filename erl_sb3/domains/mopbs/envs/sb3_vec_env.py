"""Stable-Baselines3's ``VecEnv`` over :class:`MOPBSVectorEnv`: SB3 algorithms step B episodes in
one batched call instead of B Python envs."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from erl_sb3.domains.mopbs.envs.mopbs_env import INFO_KEYS
from erl_sb3.domains.mopbs.envs.vector_env import MOPBSVectorEnv


class MOPBSVecEnv(VecEnv):
    """``MOPBSVecEnv(num_envs, scenario=..., reward=..., device=...)``: the SB3 VecEnv contract
    (an ended episode restarts in the same step; its last observation is
    ``info["terminal_observation"]``, a horizon cut is ``info["TimeLimit.truncated"]``), with each
    env's info holding what ``MOPBSEnv``'s does (per-agent rewards and alive flags, G).
    Wrap it in SB3's ``VecMonitor`` for ``ep_rew_mean``."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        self.venv = MOPBSVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=list(self._seeds))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, -1)

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        columns = [info[k] for k in INFO_KEYS]
        rows = [
            {**dict(zip(INFO_KEYS, values, strict=True)), "TimeLimit.truncated": bool(cut)}
            for *values, cut in zip(*columns, truncated, strict=True)
        ]
        for i in np.flatnonzero(terminated | truncated):
            rows[i]["terminal_observation"] = info["final_obs"][i]
        return obs, reward.astype(np.float32), terminated | truncated, rows

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
