"""The evolutionary half of MERL: SSNE operators and batched population evaluation."""

from erl_sb3.ea.archive import EliteArchive
from erl_sb3.ea.evaluation import Evaluation, PopulationEvaluator, Transitions
from erl_sb3.ea.operators import (
    FATES,
    EAConfig,
    NextGeneration,
    breed,
    crossover,
    elite_indices,
    mutate,
    next_generation,
    row_ids,
    selection_fitness,
    tournament_select,
)
from erl_sb3.ea.sharded import RayEvaluator, make_evaluator

__all__ = [
    "FATES",
    "EAConfig",
    "EliteArchive",
    "NextGeneration",
    "Evaluation",
    "PopulationEvaluator",
    "RayEvaluator",
    "Transitions",
    "breed",
    "crossover",
    "elite_indices",
    "make_evaluator",
    "mutate",
    "next_generation",
    "selection_fitness",
    "row_ids",
    "tournament_select",
]
