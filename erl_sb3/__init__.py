"""erl_sb3: Multiagent Evolutionary Reinforcement Learning (MERL) on Stable-Baselines3."""

import gymnasium as gym

from erl_sb3.domains.mopbs import MOPBSSimulator, MOPBSState, Scenario, make_scenario
from erl_sb3.domains.mopbs.envs import MOPBSEnv, MOPBSVecEnv, MOPBSVectorEnv
from erl_sb3.dqn import MultiHeadDQN
from erl_sb3.merl import MERL
from erl_sb3.td3 import MultiHeadTD3

__version__ = "0.1.0"

ENV_ID = "erl_sb3/MOPBS-v0"
if ENV_ID not in gym.registry:
    gym.register(
        ENV_ID,
        entry_point="erl_sb3.domains.mopbs.envs.mopbs_env:MOPBSEnv",
        vector_entry_point="erl_sb3.domains.mopbs.envs.vector_env:MOPBSVectorEnv",
    )

__all__ = [
    "ENV_ID",
    "MERL",
    "MOPBSEnv",
    "MOPBSVecEnv",
    "MOPBSVectorEnv",
    "MultiHeadDQN",
    "MultiHeadTD3",
    "MOPBSSimulator",
    "MOPBSState",
    "Scenario",
    "make_scenario",
]
