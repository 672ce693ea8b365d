"""MultiHeadDQN: the SB3 DQN subclass, its multi-head policy and its multi-agent replay buffer."""

from erl_sb3.dqn.buffers import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples
from erl_sb3.dqn.multihead_dqn import MultiHeadDQN
from erl_sb3.dqn.policies import MlpPolicy, MultiHeadDQNPolicy, MultiHeadQNetwork

__all__ = [
    "MlpPolicy",
    "MultiAgentReplayBuffer",
    "MultiAgentReplayBufferSamples",
    "MultiHeadDQN",
    "MultiHeadDQNPolicy",
    "MultiHeadQNetwork",
]
