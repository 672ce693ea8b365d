"""MERL as an object: the EA wrapper around MultiHeadDQN, its callbacks and its pluggable learners."""

from erl_sb3.merl.callbacks import (
    CallbackList,
    CheckpointCallback,
    FunctionCallback,
    LogTableCallback,
    MERLCallback,
    MetricsCallback,
    ProgressBarCallback,
    StopOnSignal,
)
from erl_sb3.merl.learners import LEARNERS, CloneLearner, Learner, PersistentLearner, make_learner
from erl_sb3.merl.merl import MERL, initial_population

__all__ = [
    "LEARNERS",
    "MERL",
    "CallbackList",
    "CheckpointCallback",
    "CloneLearner",
    "FunctionCallback",
    "Learner",
    "LogTableCallback",
    "MERLCallback",
    "MetricsCallback",
    "PersistentLearner",
    "ProgressBarCallback",
    "StopOnSignal",
    "initial_population",
    "make_learner",
]
