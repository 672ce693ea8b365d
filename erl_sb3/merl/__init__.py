"""MERL as an object: the EA wrapper around MultiHeadDQN, its callbacks, its pluggable learners and
critic-guided variation operators."""

from erl_sb3.merl.callbacks import (
    CallbackList,
    CheckpointCallback,
    FunctionCallback,
    LogTableCallback,
    MERLCallback,
    MetricsCallback,
    ProgressBarCallback,
    StopAtBudget,
    StopOnSignal,
)
from erl_sb3.merl.config import MERLConfig
from erl_sb3.merl.learners import (
    LEARNERS,
    CloneLearner,
    DistillLearner,
    Learner,
    PersistentLearner,
    PortfolioLearner,
    make_learner,
)
from erl_sb3.merl.merl import MERL, initial_population
from erl_sb3.merl.variation import (
    VARIATIONS,
    ArchiveCriticSteps,
    CriticSteps,
    QFilteredCrossover,
    Variation,
    make_variation,
)

__all__ = [
    "LEARNERS",
    "MERL",
    "MERLConfig",
    "VARIATIONS",
    "ArchiveCriticSteps",
    "CallbackList",
    "CheckpointCallback",
    "CloneLearner",
    "CriticSteps",
    "DistillLearner",
    "FunctionCallback",
    "Learner",
    "LogTableCallback",
    "MERLCallback",
    "MetricsCallback",
    "PersistentLearner",
    "PortfolioLearner",
    "ProgressBarCallback",
    "QFilteredCrossover",
    "StopAtBudget",
    "StopOnSignal",
    "Variation",
    "initial_population",
    "make_learner",
    "make_variation",
]
