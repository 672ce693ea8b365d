"""BenchMARL's learners on a VMAS task, run by BenchMARL's own code: ``algorithm=mappo`` (or
``qmix``, ``iql``, ...) with ``domain=vmas``.

``python -m erl_sb3.train domain=vmas scenario=navigation algorithm=mappo max_seconds=300``

The run starts from BenchMARL's base configs (``ExperimentConfig.get_from_yaml()``, the
algorithm's and ``MlpConfig``'s ``get_from_yaml()``, and its VMAS task config) and changes only
what :func:`experiment_changes` lists, each recorded in the run's ``peer.yaml`` with the versions:
the device, the scenario's actions (discrete unless ``actions: continuous``), one thread, the frame
budget, evaluation on ``eval_episodes`` episodes after every ``peer.eval_every`` iterations, csv logging only, no rendering, and a
checkpoint every ``checkpoint_every`` iterations that a resume restores (BenchMARL's
``restore_file``; ``torch.load`` reads it as weights only).

``metrics.csv`` has one row per evaluation, as MERL's has one per generation: ``env_steps`` is
BenchMARL's collected frames (one per step of one environment, as MERL counts its env steps),
``wall_time`` the seconds of collection and training (evaluation excluded, as MERL's
``eval_score`` is), ``eval_score`` the evaluation's mean return (BenchMARL's
``eval/reward/episode_reward_mean``), ``best_fitness`` the best of them so far and
``mean_fitness`` the iteration's training return. A wall-time budget (``max_seconds``) or a
SIGINT/SIGTERM ends the iteration under way with an evaluation and a checkpoint, then stops.
"""

from __future__ import annotations

import importlib.metadata
import sys
from pathlib import Path
from typing import Any

import yaml

from erl_sb3.config import ConfigError, check_integer, check_keys
from erl_sb3.runs import resolve_device
from erl_sb3.utils.io import atomic_write_bytes, read_metrics
from erl_sb3.utils.signals import StopSignals
from erl_sb3.utils.threads import set_threads

#: BenchMARL's learners that take discrete actions.
DISCRETE_PEERS = ("mappo", "ippo", "qmix", "vdn", "iql", "masac", "isac")
#: BenchMARL's learners that take continuous actions (a VMAS scenario with ``actions: continuous``).
CONTINUOUS_PEERS = ("mappo", "ippo", "masac", "isac", "maddpg", "iddpg")
PEERS = tuple(dict.fromkeys(DISCRETE_PEERS + CONTINUOUS_PEERS))
PEER_KEYS = ["frames_per_batch", "max_frames", "eval_every"]
FOLDER = "benchmarl"  # BenchMARL's own experiment folder, inside the run directory
PEER_RECORD = "peer.yaml"  # what a peer run changed in BenchMARL's configs, and the versions


def check_peer(cfg: dict[str, Any]) -> None:
    """Refuse a peer run that cannot run as configured, naming the value and what is valid."""
    check_keys("peer", cfg["peer"], PEER_KEYS)
    if cfg.get("domain") != "vmas":
        raise ConfigError(f"algorithm={cfg['algorithm']} runs BenchMARL on VMAS: give domain=vmas")
    for key in ("frames_per_batch", "max_frames"):
        if cfg["peer"][key] is not None:
            check_integer(f"peer.{key}", cfg["peer"][key], 1)
    check_integer("peer.eval_every", cfg["peer"]["eval_every"], 1)
    continuous = continuous_actions(cfg["scenario"])
    takes = CONTINUOUS_PEERS if continuous else DISCRETE_PEERS
    if cfg["algorithm"] not in takes:
        kind = "continuous" if continuous else "discrete"
        raise ConfigError(
            f"algorithm={cfg['algorithm']} does not take the scenario's {kind} actions: choose one of "
            f"{', '.join(takes)}, or set scenario.actions={'discrete' if continuous else 'continuous'}"
        )
    if cfg["eval_episodes"] < 1:
        raise ConfigError(
            f"eval_episodes={cfg['eval_episodes']} is invalid for a peer: its score is evaluated (>= 1)"
        )
    try:
        from benchmarl.environments import VmasTask
    except ImportError:
        raise ConfigError(
            f"algorithm={cfg['algorithm']} needs BenchMARL: pip install 'erl-sb3[peers]'"
        ) from None
    tasks = [t.name.lower() for t in VmasTask]
    if cfg["scenario"]["name"] not in tasks:
        raise ConfigError(
            f"scenario={cfg['scenario']['name']!r} is not one of BenchMARL's VMAS tasks: {tasks}"
        )


def continuous_actions(scenario: dict[str, Any]) -> bool:
    """Whether a VMAS scenario config asks for continuous actions (``actions: continuous``)."""
    return scenario.get("actions", "discrete") == "continuous"


def task_config(scenario: dict[str, Any]) -> dict[str, Any]:
    """BenchMARL's task config for our VMAS scenario: ``horizon`` is its ``max_steps``; ``fitness``
    is MERL's selection score, which a peer does not use; ``actions`` is BenchMARL's
    ``prefer_continuous_actions`` (:func:`experiment_changes`)."""
    settings = {k: v for k, v in scenario.items() if k not in ("name", "horizon", "fitness", "actions")}
    return {"max_steps": scenario["horizon"], **settings}


def experiment_changes(cfg: dict[str, Any], frames_per_batch: int) -> dict[str, Any]:
    """What this run changes in BenchMARL's base ``ExperimentConfig``; nothing else differs."""
    device = resolve_device(cfg["device"])
    peer = cfg["peer"]
    changes = {
        "sampling_device": device, "train_device": device, "buffer_device": device,
        "prefer_continuous_actions": continuous_actions(cfg["scenario"]),
        "evaluation_interval": frames_per_batch * peer["eval_every"], "evaluation_episodes": cfg["eval_episodes"],
        "render": False, "loggers": ["csv"], "create_json": False,
        "checkpoint_interval": frames_per_batch * cfg["checkpoint_every"], "checkpoint_at_end": True,
        "keep_checkpoints_num": 1,
    }  # fmt: skip
    if peer["frames_per_batch"] is not None:
        changes["on_policy_collected_frames_per_batch"] = changes["off_policy_collected_frames_per_batch"] = (
            frames_per_batch
        )
    if peer["max_frames"] is not None:
        changes["max_n_frames"] = peer["max_frames"]
    return changes


def peer_checkpoint(run_dir: Path) -> Path | None:
    """The newest BenchMARL checkpoint of a peer run, or None."""
    files = sorted(
        (run_dir / FOLDER).glob("*/checkpoints/checkpoint_*.pt"),
        key=lambda p: int(p.stem.removeprefix("checkpoint_")),
    )
    return files[-1] if files else None


def versions() -> dict[str, str]:
    return {p: importlib.metadata.version(p) for p in ("benchmarl", "torchrl", "tensordict", "vmas", "torch")}


def build_experiment(cfg: dict[str, Any], run_dir: Path, callback: Any, restore: Path | None) -> Any:
    """BenchMARL's Experiment for ``cfg``, from its base configs with :func:`experiment_changes`."""
    from benchmarl.algorithms import algorithm_config_registry
    from benchmarl.environments import VmasTask
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    config = ExperimentConfig.get_from_yaml()
    algorithm = algorithm_config_registry[cfg["algorithm"]].get_from_yaml()
    frames = cfg["peer"]["frames_per_batch"] or config.collected_frames_per_batch(algorithm.on_policy())
    changes = experiment_changes(cfg, frames)
    max_frames = changes.get("max_n_frames") or config.max_n_frames
    # One limit, not two: the frames or ``generations`` iterations, whichever comes first. Exploration
    # anneals over a third of the frames, as BenchMARL's does, whatever ``generations`` says.
    changes |= {"max_n_frames": None, "max_n_iters": min(cfg["generations"], -(-max_frames // frames)),
                "exploration_anneal_frames": config.exploration_anneal_frames or max_frames // 3}  # fmt: skip
    for key, value in changes.items():
        setattr(config, key, value)
    (run_dir / FOLDER).mkdir(parents=True, exist_ok=True)
    config.save_folder = str(run_dir / FOLDER)
    config.restore_file = None if restore is None else str(restore)
    task = VmasTask[cfg["scenario"]["name"].upper()].get_from_yaml()
    task_changes = {k: v for k, v in task_config(cfg["scenario"]).items() if task.config.get(k) != v}
    task.config.update(task_changes)
    record = {"algorithm": cfg["algorithm"], "versions": versions(), "experiment_changes": changes,
              "task": cfg["scenario"]["name"], "task_changes": task_changes}  # fmt: skip
    atomic_write_bytes(run_dir / PEER_RECORD, yaml.safe_dump(record, sort_keys=False).encode())
    return Experiment(
        task=task,
        algorithm_config=algorithm,
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=cfg["seed"],
        config=config,
        callbacks=[callback],
    )


def train_peer(cfg: dict[str, Any], run_dir: Path) -> tuple[Path, int | None]:
    """Run the peer into ``run_dir``, resuming from its checkpoint where it has one; returns the run
    directory and the signal that stopped it (None if it ran to its budget or its frames)."""
    set_threads(cfg["threads"])
    restore = peer_checkpoint(run_dir) if cfg.get("resume") else None  # train() checked there is one
    signals = StopSignals(raise_on_second=True)
    from erl_sb3.peers.budget import RunBudget  # imports BenchMARL

    callback = RunBudget(run_dir, signals, cfg["max_seconds"], cfg["stop_at_fitness"])
    experiment = build_experiment(cfg, run_dir, callback, restore)
    callback.start()
    signals.install()
    try:
        experiment.run()
    except RunBudget.Stopped:
        pass
    finally:
        signals.restore()
    rows = read_metrics(run_dir / "metrics.csv")
    if rows:
        last = rows[-1]
        print(f"{cfg['algorithm']}: eval return {float(last['eval_score']):.3f} after {last['env_steps']} frames, "
              f"{float(last['wall_time']):.0f} s; run directory: {run_dir}", file=sys.stderr)  # fmt: skip
    return run_dir, signals.signal
