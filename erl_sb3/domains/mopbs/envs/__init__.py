"""Gymnasium and PettingZoo envs over the one simulator core."""

from erl_sb3.domains.mopbs.envs.mopbs_env import MOPBSEnv, observation_space
from erl_sb3.domains.mopbs.envs.sb3_vec_env import MOPBSVecEnv
from erl_sb3.domains.mopbs.envs.vector_env import MOPBSVectorEnv

__all__ = ["MOPBSEnv", "MOPBSVecEnv", "MOPBSVectorEnv", "observation_space"]
