"""Gymnasium and PettingZoo envs over the one simulator core."""

from erl_sb3.envs.mopbs_env import MOPBSEnv, observation_space

__all__ = ["MOPBSEnv", "observation_space"]
