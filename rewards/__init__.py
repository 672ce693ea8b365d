"""Reward plugins: the interface, the built-ins and discovery through entry points."""

from erl_sb3.rewards.base import FunctionReward, Param, RewardError, RewardFunction
from erl_sb3.rewards.builtin import (
    DifferenceReward,
    EnvReward,
    EventsReward,
    GlobalReward,
    L1Reward,
    L2Reward,
    MixReward,
    NoReward,
)
from erl_sb3.rewards.registry import (
    GROUP,
    RewardPluginError,
    available_rewards,
    load_reward_class,
    make_reward,
)

__all__ = [
    "GROUP",
    "DifferenceReward",
    "EnvReward",
    "EventsReward",
    "FunctionReward",
    "GlobalReward",
    "L1Reward",
    "L2Reward",
    "MixReward",
    "NoReward",
    "Param",
    "RewardError",
    "RewardFunction",
    "RewardPluginError",
    "available_rewards",
    "load_reward_class",
    "make_reward",
]
