"""MultiHeadTD3: the SB3 TD3 subclass for one heading angle per agent, its multi-head actor and
per-agent critics."""

from erl_sb3.td3.multihead_td3 import MultiHeadTD3
from erl_sb3.td3.policies import MlpPolicy, MultiHeadActor, MultiHeadCritic, MultiHeadTD3Policy

__all__ = ["MlpPolicy", "MultiHeadActor", "MultiHeadCritic", "MultiHeadTD3", "MultiHeadTD3Policy"]
