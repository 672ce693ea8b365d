"""The BenchMARL callback of a peer run: our metrics rows, the wall-time budget and the stop
signals (imported only when a peer runs, since it needs BenchMARL)."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import torch
from benchmarl.experiment.callback import Callback

from erl_sb3.utils.io import MetricsCSV, budget_spent
from erl_sb3.utils.signals import StopSignals

COLUMNS = ["generation", "best_fitness", "mean_fitness", "eval_score", "env_steps", "wall_time",
           "generation_seconds", "collection_seconds", "training_seconds", "eval_seconds"]  # fmt: skip
STATE = "erl_sb3"  # our counters, kept in BenchMARL's checkpoint


def eval_return(experiment: Any, rollouts: list[Any]) -> float:
    """The evaluation's mean return as BenchMARL logs it (``eval/reward/episode_reward_mean``),
    by its logger's own rules for an episode's end and a group's rewards: each episode cut at its
    first done, each agent's rewards summed, the mean over the agents, the groups and the episodes."""
    logger = experiment.logger
    per_group = []
    for group in experiment.group_map:
        returns = []
        for td in rollouts:
            done = logger._get_global_done(td).reshape(td.batch_size[0], -1).any(-1).nonzero()
            td = td[: int(done[0]) + 1] if done.numel() else td
            returns.append(logger._get_reward(group, td).sum(0).mean())
        per_group.append(torch.stack(returns))
    return float(torch.stack(per_group).mean(0).mean())


class RunBudget(Callback):
    """Writes a metrics row after each evaluation, with the wall time of collection and training
    alone. Once ``max_seconds`` or ``stop_at_fitness`` is reached, or a stop signal came, the
    iteration under way is evaluated and checkpointed, and the next collected batch ends the loop
    (:class:`Stopped`)."""

    class Stopped(KeyboardInterrupt):
        """Ends BenchMARL's loop (which closes its experiment on a KeyboardInterrupt)."""

    def __init__(
        self, run_dir: Path, signals: StopSignals, max_seconds: float | None, stop_at_fitness: float | None
    ) -> None:
        super().__init__()
        self.run_dir, self.signals = run_dir, signals
        self.max_seconds, self.stop_at_fitness = max_seconds, stop_at_fitness
        self.wall = self.eval_seconds = 0.0
        self.best = -math.inf
        self.stopping = False
        self.metrics: MetricsCSV | None = None

    def on_load_state_dict(self, state_dict: dict[str, Any]) -> None:
        state = state_dict[STATE]
        self.wall, self.eval_seconds, self.best = state["wall"], state["eval_seconds"], state["best"]

    def on_state_dict(self, state_dict: dict[str, Any]) -> None:
        state_dict[STATE] = {"wall": self.spent(), "eval_seconds": self.eval_seconds, "best": self.best}

    def start(self) -> None:
        """Start the clock as BenchMARL's loop starts; a resume goes on from its checkpoint's."""
        self.base, self.eval_seconds = self.wall, 0.0
        self.t_start = self.t_mark = time.perf_counter()
        n = self.experiment.n_iters_performed
        self.metrics = MetricsCSV(self.run_dir / "metrics.csv", COLUMNS, keep_before=n)

    def spent(self) -> float:
        """Wall seconds of collection and training, resumed parts included."""
        return self.base + time.perf_counter() - self.t_start - self.eval_seconds

    def on_batch_collected(self, batch: Any) -> None:
        if self.stopping:
            raise self.Stopped
        now = time.perf_counter()
        self.collection, self.t_mark = now - self.t_mark, now

    def on_train_end(self, training_td: Any, group: str) -> None:
        if group != list(self.experiment.train_group_map)[-1]:
            return
        now = time.perf_counter()
        self.training, self.t_mark = now - self.t_mark, now
        spent = budget_spent(self.spent(), self.best, self.max_seconds, self.stop_at_fitness)
        if spent is not None or self.signals.signal is not None:
            self.stopping = True
            config = self.experiment.config
            config.evaluation_interval = config.checkpoint_interval = config.collected_frames_per_batch(
                self.experiment.on_policy
            )

    def on_evaluation_end(self, rollouts: list[Any]) -> None:
        now = time.perf_counter()
        seconds, self.t_mark = now - self.t_mark, now
        self.eval_seconds += seconds
        score = eval_return(self.experiment, rollouts)
        self.best = max(self.best, score)
        assert self.metrics is not None
        self.metrics.write({
            "generation": self.experiment.n_iters_performed, "best_fitness": self.best,
            "mean_fitness": float(self.experiment.mean_return), "eval_score": score,
            "env_steps": self.experiment.total_frames, "wall_time": self.spent(),
            "generation_seconds": self.collection + self.training, "collection_seconds": self.collection,
            "training_seconds": self.training, "eval_seconds": seconds,
        })  # fmt: skip
