"""MERL training (paper Algorithm 1): ``python -m erl_sb3.train reward=l1 seed=3``.

Each generation: evaluate the unevaluated members of the population in one batched simulation
(their transitions go into the replay buffer) -> pick the champion -> load it into MultiHeadDQN,
take ``dqn.gradient_steps`` head updates -> evaluate that RL copy -> next population = elites +
RL copy + children (tournament selection, crossover, mutation). ``reward=none`` runs EA-only.

Every key is documented in configs/train.yaml; ``print_config=true`` prints the resolved config.
"""

from __future__ import annotations

import io
import math
import pickle
import signal
import sys
import time
from collections.abc import Callable, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat
from stable_baselines3.common.utils import set_random_seed
from tqdm import tqdm

from erl_sb3.config import ConfigError, check_keys, compose, to_yaml
from erl_sb3.dqn import MultiHeadDQN
from erl_sb3.ea import (
    EAConfig,
    PopulationEvaluator,
    elite_indices,
    next_generation,
    row_ids,
    selection_fitness,
)
from erl_sb3.envs import MOPBSEnv
from erl_sb3.rewards import RewardFunction, make_reward
from erl_sb3.sim import MOPBSSimulator, Scenario, make_scenario
from erl_sb3.sim.render import save_trajectory, trajectory_arrays
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.io import MetricsCSV, atomic_open, atomic_torch_save, atomic_write_bytes

METRICS = [
    "generation", "best_fitness", "mean_fitness", "median_fitness", "rl_fitness", "champion_tasks",
    "champion_alive", "dqn_loss", "buffer_size", "env_steps", "generation_seconds", "wall_time",
]  # fmt: skip
DQN_KEYS = [
    "net_arch", "head_arch", "heading", "learning_rate", "gamma", "batch_size", "gradient_steps", "buffer_size",
    "target_update_interval", "tau", "loss", "max_grad_norm", "train_trunk",
]  # fmt: skip
RESUME_KEYS = {"resume", "generations", "progress", "checkpoint_every", "device", "print_config"}
CHECKPOINT = "checkpoint.pt"


def resolve_device(device: str) -> str:
    """``auto`` -> cuda when present, else cpu; a CUDA device that is not there is an error."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    try:
        torch.device(device)
    except (RuntimeError, TypeError) as e:
        raise ConfigError(f"device={device!r} is invalid: use cpu, cuda, cuda:N or auto") from e
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device={device!r}: no CUDA device is available here (use cpu or auto)")
    return device


def make_model(
    cfg: dict[str, Any],
    scenario: Scenario,
    reward: RewardFunction,
    device: str,
    env: MOPBSEnv | None = None,
    **extra: Any,
) -> MultiHeadDQN:
    """The MultiHeadDQN learner for ``cfg['dqn']`` on the scenario's spaces. MERL drives it by
    ``train()`` alone (no exploration, no warm-up); ``extra`` replaces any argument (the RL-only
    baseline sets its exploration, train frequency and ``train_trunk`` there)."""
    d = cfg["dqn"]
    check_keys("dqn", d, DQN_KEYS)
    kwargs = dict(
        learning_rate=d["learning_rate"], buffer_size=d["buffer_size"], batch_size=d["batch_size"],
        gamma=d["gamma"], tau=d["tau"], target_update_interval=d["target_update_interval"],
        max_grad_norm=d["max_grad_norm"], loss=d["loss"], train_trunk=d["train_trunk"], learning_starts=0,
        exploration_initial_eps=0.0, exploration_final_eps=0.0,
        policy_kwargs={"net_arch": list(d["net_arch"]), "head_arch": list(d["head_arch"]), "heading": d["heading"]},
        seed=cfg["seed"], device=device,
    )  # fmt: skip
    env = env if env is not None else MOPBSEnv(scenario=scenario, reward=reward)
    model = MultiHeadDQN("MlpPolicy", env, **{**kwargs, **extra})
    model.mopbs_scenario = scenario.to_dict()  # saved in every zip, so a policy knows its scenario
    return model


def initial_population(model: MultiHeadDQN, k: int) -> torch.Tensor:
    """(k, D) freshly initialized networks (PyTorch's default layer init, global seeded RNG)."""
    vectors = []
    for _ in range(k):
        for layer in model.q_net.modules():
            if hasattr(layer, "reset_parameters"):
                layer.reset_parameters()
        vectors.append(model.parameters_to_vector())
    return torch.stack(vectors)


def save_policy(model: MultiHeadDQN, vector: torch.Tensor, path: Path) -> None:
    """``vector`` as an SB3 zip that ``MultiHeadDQN.load`` opens (written atomically)."""
    model.vector_to_parameters(vector)
    with atomic_open(path) as f:
        model.save(f, exclude=["replay_buffer"])


def draw_policy(evaluator: PopulationEvaluator, vector: torch.Tensor, path: Path, seed: int) -> float:
    """Trajectory PNG of one greedy episode of ``vector``; returns its G."""
    ev = evaluator.evaluate(vector[None], 1, torch.Generator().manual_seed(seed), keep_history=True)
    save_trajectory(path, evaluator.sim.scenario, **trajectory_arrays(ev.history))
    return float(ev.fitness[0])


class TrainingStopped(KeyboardInterrupt):
    """Raised by :func:`train` after a SIGINT/SIGTERM, once the run's checkpoint is written; it is a
    KeyboardInterrupt so that callers (Optuna, worker pools) stop too instead of carrying on."""

    def __init__(self, run_dir: Path, generation: int, signum: int) -> None:
        super().__init__(
            f"stopped by signal {signum} after generation {generation}; continue with resume={run_dir}"
        )
        self.run_dir, self.generation = run_dir, generation


class StopRequest:
    """SIGINT/SIGTERM set a flag; the loop checkpoints after the current generation and exits."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signal is not None:  # a second signal: stop now (files are written atomically)
            raise KeyboardInterrupt
        self.signal = signum

    def restore(self) -> None:
        for s, handler in self._old.items():
            signal.signal(s, handler)


def run_directory(cfg: dict[str, Any]) -> Path:
    if cfg.get("resume"):
        return Path(cfg["resume"])
    name = cfg["name"] or f"{cfg['reward']['name']}-seed{cfg['seed']}-{datetime.now():%Y%m%d-%H%M%S-%f}"
    run_dir = Path(cfg["runs_dir"]) / name
    if (run_dir / CHECKPOINT).exists():
        raise FileExistsError(
            f"{run_dir} already holds a run: continue it with resume={run_dir}, or pick another name"
        )
    return run_dir


def train(cfg: dict[str, Any], callback: Callable[[int, dict[str, float]], None] | None = None) -> Path:
    """Run MERL for ``cfg`` (a composed train config); returns the run directory.

    ``callback(generation, metrics_row)`` runs after each generation's row is written (Optuna's
    pruning hook raises from it; the run then ends there, keeping its last checkpoint).
    """
    run_dir = run_directory(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(run_dir / "config.yaml", to_yaml(cfg).encode())
    if cfg["algorithm"] == "dqn":
        from erl_sb3.rl_only import train_dqn

        return train_dqn(cfg, run_dir)
    device = resolve_device(cfg["device"])
    if cfg["threads"]:
        torch.set_num_threads(cfg["threads"])
    ea = EAConfig(**_checked("ea", cfg["ea"], EAConfig))
    scenario = make_scenario(cfg["scenario"])
    reward = make_reward(cfg["reward"])
    sim = MOPBSSimulator(scenario, device=device)

    set_random_seed(cfg["seed"])
    model = make_model(cfg, scenario, reward, device)
    evaluator = PopulationEvaluator(sim, model.q_net, reward)
    rows = row_ids(model.q_net)
    generator = torch.Generator().manual_seed(cfg["seed"])
    k = ea.population_size

    start, env_steps, wall_offset = 0, 0, 0.0
    population = initial_population(model, k).to(device)
    scores = torch.full((k, 4), math.nan)  # per member: mean G, tasks completed, agents alive, reach
    # The best member ever (by selection fitness) and its scores; none yet: G = -inf, reach 0.
    best_vector, best_scores = population[0].clone(), torch.tensor([-math.inf, 0.0, 0.0, 0.0])
    if (run_dir / CHECKPOINT).exists():
        ckpt = torch.load(run_dir / CHECKPOINT, weights_only=False, map_location=device)
        model = MultiHeadDQN.load(io.BytesIO(ckpt["model"]), env=model.get_env(), device=device)
        model.replay_buffer = pickle.loads(ckpt["replay_buffer"])
        evaluator = PopulationEvaluator(sim, model.q_net, reward)
        population, scores = ckpt["population"].to(device), ckpt["scores"]
        best_vector, best_scores = ckpt["best_vector"].to(device), ckpt["best_scores"]
        start, env_steps, wall_offset = ckpt["generation"], ckpt["env_steps"], ckpt["wall_time"]
        generator.set_state(ckpt["generator"])
        torch.set_rng_state(ckpt["torch_rng"])
        np.random.set_state(ckpt["numpy_rng"])  # noqa: NPY002 - SB3 draws from the global generator
    model.set_logger(Logger(str(run_dir), [TensorBoardOutputFormat(str(run_dir / "tb"))]))
    metrics = MetricsCSV(run_dir / "metrics.csv", METRICS, keep_before=start)
    stop = StopRequest()
    t0 = time.perf_counter() - wall_offset

    def checkpoint(next_generation: int) -> None:
        model_zip = io.BytesIO()
        model.save(model_zip, exclude=["replay_buffer"])
        state = {
            "generation": next_generation, "population": population.cpu(), "scores": scores,
            "best_vector": best_vector.cpu(), "best_scores": best_scores, "env_steps": env_steps,
            "wall_time": time.perf_counter() - t0, "generator": generator.get_state(),
            "torch_rng": torch.get_rng_state(), "numpy_rng": np.random.get_state(),  # noqa: NPY002
            "model": model_zip.getvalue(), "replay_buffer": pickle.dumps(model.replay_buffer),
        }  # fmt: skip
        atomic_torch_save(state, run_dir / CHECKPOINT)

    bar = tqdm(range(start, cfg["generations"]), initial=start, total=cfg["generations"],
               desc="MERL", unit="gen", disable=not cfg["progress"], file=sys.stderr)  # fmt: skip
    try:
        for gen in bar:
            t_gen = time.perf_counter()
            # 1. Evaluate every unevaluated member (or all, with ea.reevaluate) in one batch; keep the transitions.
            todo = (scores[:, 0].isnan() | ea.reevaluate).nonzero().squeeze(1)
            ev = evaluator.evaluate(
                population[todo.to(device)], ea.episodes, generator, ea.epsilon, collect=reward.dense
            )
            scores[todo] = ev.scores
            fitness = scores[:, 0]
            env_steps += ev.env_steps
            if ev.transitions is not None:
                model.replay_buffer.extend_batch(*ev.transitions)
            # 2. The champion.
            ranked = selection_fitness(scores, ea)
            champ = int(elite_indices(ranked, 1)[0])
            champ_scores = scores[champ].clone()
            if _ranks_above(champ_scores, best_scores, ea):
                best_vector, best_scores = population[champ].clone(), champ_scores
            stats = {"best_fitness": float(fitness.max()), "mean_fitness": float(fitness.mean()),
                     "median_fitness": float(fitness.median())}  # fmt: skip
            # 3. RL: the champion's heads learn from the buffer; the trained copy is evaluated.
            # ea.rl_learner=persistent loads a champion only at the first migration, generation 0
            # (the buffer is never empty after it), and the learner trains on from there.
            rl_vector, rl_scores, loss = None, torch.full((1, 4), math.nan), math.nan
            migrate = reward.dense and ea.rl_every > 0 and gen % ea.rl_every == 0
            migrate = migrate and model.replay_buffer.n_transitions > 0
            if migrate:
                if ea.rl_learner == "clone" or gen == 0:
                    model.vector_to_parameters(population[champ])
                model.train(cfg["dqn"]["gradient_steps"], cfg["dqn"]["batch_size"])
                loss = model.last_loss
                rl_vector = model.parameters_to_vector().to(device)
                ev_rl = evaluator.evaluate(rl_vector[None], ea.episodes, generator, ea.epsilon, collect=True)
                rl_scores = ev_rl.scores
                env_steps += ev_rl.env_steps
                model.replay_buffer.extend_batch(*ev_rl.transitions)
                if _ranks_above(rl_scores[0], best_scores, ea):
                    best_vector, best_scores = rl_vector.clone(), rl_scores[0].clone()
            # 4. The next generation: elites, the RL copy, children.
            population, scores = next_generation(
                population, scores, rl_vector, rl_scores[0], ea, rows, generator
            )

            row = {
                "generation": gen, **stats, "rl_fitness": float(rl_scores[0, 0]),
                "champion_tasks": float(champ_scores[1]), "champion_alive": float(champ_scores[2]),
                "dqn_loss": loss, "buffer_size": model.replay_buffer.n_transitions,
                "env_steps": env_steps, "generation_seconds": time.perf_counter() - t_gen,
                "wall_time": time.perf_counter() - t0,
            }  # fmt: skip
            metrics.write(row, model.logger)
            if callback is not None:
                callback(gen, row)
            bar.set_postfix(best=f"{float(best_scores[0]):.2f}", rl=f"{float(rl_scores[0, 0]):.2f}")
            last = gen + 1 == cfg["generations"]
            if last or stop.signal is not None or (gen + 1) % cfg["checkpoint_every"] == 0:
                checkpoint(gen + 1)
            if stop.signal is not None and not last:
                break
        save_policy(model, best_vector, run_dir / "best_policy.zip")
        g = draw_policy(evaluator, best_vector, run_dir / "trajectory.png", cfg["seed"])
        if stop.signal is not None and not last:
            raise TrainingStopped(run_dir, gen, stop.signal)
        tqdm.write(f"best G {float(best_scores[0]):.2f} (drawn episode: G {g:.0f}); run directory: {run_dir}")
    finally:
        bar.close()
        metrics.close()
        model.logger.close()
        stop.restore()
    return run_dir


def _ranks_above(row: torch.Tensor, other: torch.Tensor, ea: EAConfig) -> bool:
    """Whether a member's scores ``row`` rank above ``other``'s for selection."""
    both = selection_fitness(torch.stack([row, other]), ea)
    return bool(both[0] > both[1])


def _checked(section: str, values: dict[str, Any], cls: type) -> dict[str, Any]:
    import dataclasses

    check_keys(section, values, [f.name for f in dataclasses.fields(cls)])
    return values


def parse_cli(argv: Sequence[str]) -> dict[str, Any]:
    """The resolved config for the command line; on resume, the run's saved config with only the
    resumable keys (``generations``, ``progress``, ``checkpoint_every``, ``device``) changed."""
    cfg = compose(argv)
    if cfg.get("resume"):
        saved = Path(cfg["resume"]) / "config.yaml"
        if not saved.exists():
            raise ConfigError(f"resume={cfg['resume']!r}: no config.yaml there, so it is not a run directory")
        given = {item.split("=", 1)[0].lstrip("+") for item in argv}
        extra = given - RESUME_KEYS
        if extra:
            raise ConfigError(f"on resume only {sorted(RESUME_KEYS)} can change; got {sorted(extra)}")
        resumed = yaml.safe_load(saved.read_text())
        for key in given:
            resumed[key] = cfg[key]
        cfg = resumed
    return cfg


def validate(cfg: dict[str, Any]) -> None:
    """Build every configured piece once, so a bad value fails before any file is written."""
    check_keys("config", cfg, compose([]).keys())
    EAConfig(**_checked("ea", cfg["ea"], EAConfig))
    check_keys("dqn", cfg["dqn"], DQN_KEYS)
    if cfg["algorithm"] not in ("merl", "dqn"):
        raise ConfigError(
            f"algorithm={cfg['algorithm']!r} is invalid: choose 'merl' or 'dqn' (the RL-only baseline)"
        )
    if cfg["algorithm"] == "dqn" and cfg.get("resume"):
        raise ConfigError("an RL-only (algorithm=dqn) run cannot resume: rerun it")
    from erl_sb3.rl_only import RL_ONLY_KEYS

    check_keys("rl_only", cfg["rl_only"], RL_ONLY_KEYS)
    make_scenario(cfg["scenario"])
    make_reward(cfg["reward"])
    resolve_device(cfg["device"])
    for key in ("generations", "checkpoint_every", "seed"):
        if isinstance(cfg[key], bool) or not isinstance(cfg[key], int) or cfg[key] < (key != "seed"):
            raise ConfigError(f"{key}={cfg[key]!r} is invalid: expected an integer >= {int(key != 'seed')}")


def _parse(argv: list[str]) -> dict[str, Any]:
    cfg = parse_cli(argv)
    validate(cfg)
    if not cfg.get("resume") and not cfg["print_config"]:
        run_directory(cfg)  # refuses to overwrite an existing run
    return cfg


def _run(cfg: dict[str, Any]) -> None:
    if cfg["print_config"]:
        print(to_yaml(cfg), end="")
    else:
        train(cfg)


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, _run)


if __name__ == "__main__":
    sys.exit(main())
