"""The evolutionary half of MERL: SSNE operators and batched population evaluation."""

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

__all__ = [
    "FATES",
    "EAConfig",
    "NextGeneration",
    "Evaluation",
    "PopulationEvaluator",
    "Transitions",
    "breed",
    "crossover",
    "elite_indices",
    "mutate",
    "next_generation",
    "selection_fitness",
    "row_ids",
    "tournament_select",
]
