"""The RL-only baseline: MultiHeadDQN learning on the Gymnasium env alone (``algorithm=dqn``).

It writes the same run directory as MERL: one metrics row per "generation" of
``rl_only.steps_per_generation`` env steps, with the greedy policy's G (``rl_fitness``) and the
best G so far (``best_fitness``); ``wall_time`` leaves those evaluations out, as MERL's leaves out
its ``eval_score``; plus ``best_policy.zip`` and ``trajectory.png``. A stopped
RL-only run does not resume: rerun it (SB3's ``learn`` keeps env and schedule state that a
checkpoint would have to freeze mid-episode).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat
from stable_baselines3.common.utils import set_random_seed

from erl_sb3.domains import Domain
from erl_sb3.dqn import MultiHeadDQN
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.merl.callbacks import champion_columns, metrics_columns
from erl_sb3.rewards import RewardFunction, make_reward
from erl_sb3.runs import draw_policy, make_domain_of, make_model, resolve_device, save_policy
from erl_sb3.utils.io import MetricsCSV, budget_spent
from erl_sb3.utils.threads import set_threads

RL_ONLY_KEYS = ["steps_per_generation", "learning_starts", "train_freq", "gradient_steps",
                "exploration_fraction", "exploration_final_eps"]  # fmt: skip


class GenerationCallback(BaseCallback):
    """Every ``steps`` env steps: evaluate the greedy policy in the batched simulator, write a row;
    stop once ``max_seconds`` of wall time (evaluations excluded, as MERL's are) or the goal
    ``stop_at_fitness`` is reached."""

    def __init__(
        self,
        steps: int,
        evaluator: PopulationEvaluator,
        metrics: MetricsCSV,
        seed: int,
        episodes: int = 1,
        max_seconds: float | None = None,
        stop_at_fitness: float | None = None,
    ) -> None:
        super().__init__()
        self.steps, self.evaluator, self.metrics, self.seed = steps, evaluator, metrics, seed
        self.episodes, self.max_seconds, self.stop_at_fitness = episodes, max_seconds, stop_at_fitness
        self.best_fitness, self.best_vector = -math.inf, None
        self.t0 = self.t_gen = time.perf_counter()
        self.eval_seconds = 0.0

    def _on_step(self) -> bool:
        if self.num_timesteps % self.steps:
            return True
        gen = self.num_timesteps // self.steps - 1
        t_eval = time.perf_counter()
        vector = self.model.parameters_to_vector()
        ev = self.evaluator.evaluate(vector[None], self.episodes, torch.Generator().manual_seed(self.seed))
        g = float(ev.fitness[0])
        if g > self.best_fitness:
            self.best_fitness, self.best_vector = g, vector
        loss = self.model.logger.name_to_value.get("train/loss", math.nan)
        now = time.perf_counter()
        self.eval_seconds += now - t_eval
        wall = now - self.t0 - self.eval_seconds
        row = {
            "generation": gen, "best_fitness": self.best_fitness, "mean_fitness": g, "median_fitness": g,
            "rl_fitness": g, "rl_fate": "", **champion_columns(self.evaluator.sim, ev.scores[0]),
            "dqn_loss": loss, "buffer_size": self.model.replay_buffer.n_transitions, "env_steps": self.num_timesteps,
            "generation_seconds": now - self.t_gen, "wall_time": wall,
        }  # fmt: skip
        if "eval_score" in self.metrics.fields:
            row["eval_score"] = g
        self.t_gen = now
        self.metrics.write(row, self.logger)
        return budget_spent(wall, self.best_fitness, self.max_seconds, self.stop_at_fitness) is None


def make_dqn(cfg: dict[str, Any], domain: Domain, reward: RewardFunction, device: str) -> MultiHeadDQN:
    """The RL-only baseline's learner: the whole network trained, epsilon-greedy, on a seeded env."""
    r = cfg["rl_only"]
    env = domain.make_env(reward)
    env.reset(seed=cfg["seed"])
    env.action_space.seed(cfg["seed"])
    return make_model(
        cfg, domain, reward, device, env=env, train_trunk=True, learning_starts=r["learning_starts"],
        train_freq=r["train_freq"], gradient_steps=r["gradient_steps"], exploration_initial_eps=1.0,
        exploration_fraction=r["exploration_fraction"], exploration_final_eps=r["exploration_final_eps"],
    )  # fmt: skip


def train_dqn(cfg: dict[str, Any], run_dir: Path) -> Path:
    """Train the RL-only baseline for ``cfg['generations']`` generations into ``run_dir``."""
    r = cfg["rl_only"]
    device = resolve_device(cfg["device"])
    set_threads(cfg["threads"])
    domain = make_domain_of(cfg, device)
    reward = make_reward(cfg["reward"])
    set_random_seed(cfg["seed"])
    model = make_dqn(cfg, domain, reward, device)
    model.set_logger(Logger(str(run_dir), [TensorBoardOutputFormat(str(run_dir / "tb"))]))
    evaluator = PopulationEvaluator(domain, model.population_net)
    columns = metrics_columns(domain.champion_scores, cfg["eval_episodes"] > 0)
    metrics = MetricsCSV(run_dir / "metrics.csv", columns, keep_before=0)
    episodes = max(1, cfg["eval_episodes"])
    callback = GenerationCallback(r["steps_per_generation"], evaluator, metrics, cfg["seed"], episodes,
                                  cfg["max_seconds"], cfg["stop_at_fitness"])  # fmt: skip
    try:
        model.learn(cfg["generations"] * r["steps_per_generation"], callback=callback,
                    log_interval=None, progress_bar=cfg["progress"])  # fmt: skip
    finally:
        model.logger.close()
    model.vector_to_parameters(callback.best_vector)
    save_policy(model, run_dir / "best_policy.zip")
    draw_policy(evaluator, callback.best_vector, run_dir / "trajectory.png", cfg["seed"])
    print(
        f"best {domain.score_names[0]} {callback.best_fitness:.2f}; run directory: {run_dir}", file=sys.stderr
    )
    return run_dir
