"""What a learner, a variation or a callback sees of a MERL run: a Protocol, so that those modules
need not import :class:`~erl_sb3.merl.merl.MERL` (which imports them)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import torch

if TYPE_CHECKING:
    from erl_sb3.dqn import MultiHeadDQN
    from erl_sb3.ea import EAConfig, PopulationEvaluator
    from erl_sb3.ea.archive import EliteArchive
    from erl_sb3.merl.config import MERLConfig
    from erl_sb3.merl.distill import DistillConfig


class MERLRun(Protocol):
    """The attributes and methods of :class:`~erl_sb3.merl.merl.MERL` that its plugins use."""

    model: MultiHeadDQN
    ea: EAConfig
    config: MERLConfig
    device: torch.device
    population: torch.Tensor
    scores: torch.Tensor
    best_vector: torch.Tensor
    best_scores: torch.Tensor
    num_generations: int
    env_steps: int
    evaluator: PopulationEvaluator
    distillation: DistillConfig
    rows: torch.Tensor
    variation: Any
    archive: EliteArchive | None
    generator: torch.Generator

    def pending_steps(self) -> int: ...

    def train_model(self) -> None: ...

    def evaluate_population(self) -> None: ...

    def best_policy(self) -> MultiHeadDQN: ...

    def save(self, run_dir: str | Path, replay_buffer: bool = True) -> Path: ...
