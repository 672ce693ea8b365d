"""MERL training from the command line: ``python -m erl_sb3.train reward=l1 seed=3``.

config -> objects (:func:`build`: a :class:`MultiHeadDQN`, an :class:`EAConfig`, a learner, a
:class:`MERL`) -> ``MERL.learn`` with the run directory's callbacks (metrics and TensorBoard,
checkpoints and the best policy, the stop on SIGINT/SIGTERM). ``reward=none`` runs EA-only;
``algorithm=dqn`` the RL-only baseline; ``algorithm=mappo`` (or another of BenchMARL's learners,
:data:`erl_sb3.peers.PEERS`) a peer on VMAS, run by BenchMARL (:mod:`erl_sb3.peers.benchmarl`).

Every key is documented in configs/train.yaml; ``print_config=true`` prints the resolved config.
"""

from __future__ import annotations

import dataclasses
import errno
import importlib.util
import math
import re
import shutil
import sys
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.utils import set_random_seed

from erl_sb3.config import (
    GROUPS,
    KEY_ALIASES,
    PRESETS,
    ConfigError,
    canonical,
    check_integer,
    check_keys,
    compose,
    config_help,
    dotted_items,
    to_yaml,
)
from erl_sb3.ea import EAConfig
from erl_sb3.merl import (
    MERL,
    CallbackList,
    CheckpointCallback,
    MERLCallback,
    MetricsCallback,
    StopAtBudget,
    StopOnSignal,
)
from erl_sb3.merl.callbacks import CHECKPOINT_POLICIES
from erl_sb3.merl.checkpoint import CHECKPOINT, read_checkpoint
from erl_sb3.merl.config import MERLConfig, moved_to_merl
from erl_sb3.merl.learners import make_learner
from erl_sb3.merl.merl import check_domain_use, check_model_use
from erl_sb3.merl.variation import check_archive_use, make_variation
from erl_sb3.peers import PEERS, check_peer, peer_checkpoint, train_peer
from erl_sb3.rewards import make_reward
from erl_sb3.rl_only import RL_ONLY_KEYS, train_dqn
from erl_sb3.runs import (
    RESUME_KEYS,
    check_dqn,
    make_domain_of,
    make_model,
    resolve_device,
)
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.errors import ReportedError
from erl_sb3.utils.io import STOPS, atomic_write_bytes, budget_spent, read_metrics, run_lock
from erl_sb3.utils.threads import resolve_threads


class TrainingStopped(KeyboardInterrupt):
    """Raised by :func:`train` after a SIGINT/SIGTERM, once the run's checkpoint is written; it is a
    KeyboardInterrupt so that callers (Optuna, worker pools) stop too instead of carrying on."""

    def __init__(self, run_dir: Path, generation: int, signum: int) -> None:
        super().__init__(
            f"stopped by signal {signum} after generation {generation}; continue with resume={run_dir}"
        )
        self.run_dir, self.generation, self.signum = run_dir, generation, signum

    def __reduce__(self) -> tuple[type, tuple[Path, int, int]]:
        # So that it pickles back from a worker process with its arguments.
        return type(self), (self.run_dir, self.generation, self.signum)


def run_directory(cfg: dict[str, Any]) -> Path:
    """The run's directory; a new run never takes one that already holds a run's files. A default
    name is ``<reward>-seed<seed>-<time>`` with anything but letters, digits, ``.``, ``_`` and ``-``
    as ``_`` (a reward ``package.module:Class`` has a colon, which Windows and some tools refuse)."""
    if cfg.get("resume"):
        return Path(cfg["resume"])
    reward = re.sub(r"[^A-Za-z0-9._-]+", "_", str(cfg["reward"]["name"]))
    name = cfg["name"] or f"{reward}-seed{cfg['seed']}-{datetime.now():%Y%m%d-%H%M%S-%f}"
    run_dir = Path(cfg["runs_dir"]) / name
    if (run_dir / CHECKPOINT).exists() or (run_dir / "metrics.csv").exists():
        raise FileExistsError(
            f"{run_dir} already holds a run: continue it with resume={run_dir}, or pick another name"
        )
    return run_dir


def resume_checkpoint(cfg: dict[str, Any]) -> dict[str, Any] | None:
    """The checkpoint a ``resume=`` run continues from, read and checked before anything is written;
    None for a new run. A run directory without one is refused: resuming would start it over."""
    if not cfg.get("resume"):
        return None
    if cfg["algorithm"] in PEERS:
        if peer_checkpoint(Path(cfg["resume"])) is None:
            raise FileNotFoundError(
                f"resume={cfg['resume']}: this peer run has no BenchMARL checkpoint to go on from"
            )
        return None
    path = Path(cfg["resume"]) / CHECKPOINT
    if not path.exists():
        raise FileNotFoundError(
            f"resume={cfg['resume']}: there is no {CHECKPOINT} to continue from (its metrics.csv and "
            "best_policy.zip would be overwritten): rerun under a new name, or restore the checkpoint"
        )
    return read_checkpoint(path)


def build(cfg: dict[str, Any]) -> MERL:
    """The MERL object that a composed train config describes: the learner, the EA and the scenario's
    env with its reward; the global RNGs are seeded with ``cfg['seed']`` first."""
    device = resolve_device(cfg["device"])
    ea = EAConfig(**_checked("ea", cfg["ea"], EAConfig))
    config = MERLConfig(**_checked("merl", cfg["merl"], MERLConfig))
    domain = make_domain_of(cfg, device)
    reward = make_reward(cfg["reward"])
    set_random_seed(cfg["seed"])
    model = make_model(cfg, domain, reward, device)
    return MERL(
        model,
        ea=ea,
        config=config,
        seed=cfg["seed"],
        threads=cfg["threads"],
        eval_episodes=cfg["eval_episodes"],
    )


def train(cfg: dict[str, Any], callback: MERLCallback | Any = None) -> Path:
    """Run ``cfg`` (a composed train config) into its run directory, resuming it if it holds a
    checkpoint; returns the run directory. ``callback`` (a MERLCallback, a list, or a function
    ``fn(merl, row)``) runs after each generation's row is written; returning False stops the run
    there, with its checkpoint and best policy written. A new run that stops or fails before its
    first generation is written leaves no directory behind; a full disk or a deleted run directory
    is a :class:`RunStorageError`, with the last checkpoint left as it was."""
    run_dir = run_directory(cfg)
    ckpt = resume_checkpoint(cfg)
    if ckpt is not None and ckpt["generation"] >= cfg["generations"]:
        print(f"{run_dir} has run {ckpt['generation']} generations and generations={cfg['generations']}: "
              f"nothing to do (give generations= above {ckpt['generation']} to go on)", file=sys.stderr)  # fmt: skip
        return run_dir
    wall, best = _spent_so_far(cfg, run_dir, ckpt)
    spent = None if wall is None else budget_spent(wall, best, cfg["max_seconds"], cfg["stop_at_fitness"])
    if spent is not None:
        reached = f"{wall:.0f} s" if spent == "max_seconds" else f"fitness {best:g}"
        print(f"{run_dir} has reached {reached} and {spent}={cfg[spent]}: nothing to do (give {spent}= above "
              f"{cfg[spent]} to go on)", file=sys.stderr)  # fmt: skip
        return run_dir
    fresh = not run_dir.exists()
    print(f"run directory: {run_dir}", flush=True)
    try:
        with run_lock(run_dir):
            atomic_write_bytes(run_dir / "config.yaml", to_yaml(cfg).encode())
            if cfg["algorithm"] == "dqn":
                return train_dqn(cfg, run_dir)
            if cfg["algorithm"] in PEERS:
                return _train_peer(cfg, run_dir)
            return _train_merl(cfg, run_dir, ckpt, callback)
    except BaseException as e:
        storage = isinstance(e, OSError) and (e.errno in STORAGE_ERRNOS or not run_dir.exists())
        error = RunStorageError(run_dir, e) if storage else None  # before a clean-up below
        if fresh and not (run_dir / CHECKPOINT).exists() and not _has_rows(run_dir):
            shutil.rmtree(run_dir, ignore_errors=True)
        if error is not None:
            raise error from e
        raise


def _spent_so_far(
    cfg: dict[str, Any], run_dir: Path, ckpt: dict[str, Any] | None
) -> tuple[float | None, float]:
    """A resumed run's wall time and best fitness so far (None for a new run): its checkpoint's, or
    a peer's last metrics row."""
    if ckpt is not None:
        return ckpt["wall_time"], float(ckpt["best_scores"][0])
    rows = read_metrics(run_dir / "metrics.csv") if cfg.get("resume") and cfg["algorithm"] in PEERS else []
    return (float(rows[-1]["wall_time"]), float(rows[-1]["best_fitness"])) if rows else (None, -math.inf)


def _train_peer(cfg: dict[str, Any], run_dir: Path) -> Path:
    run_dir, signum = train_peer(cfg, run_dir)
    if signum is not None:
        rows = read_metrics(run_dir / "metrics.csv")
        raise TrainingStopped(run_dir, int(rows[-1]["generation"]) if rows else -1, signum)
    return run_dir


#: OS errors that the machine, not the run, caused: a full disk or quota, a read-only or failing one.
STORAGE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO}


class RunStorageError(ReportedError, OSError):
    """Writing a run's files failed (a full disk, a deleted run directory): the run stopped, and its
    last checkpoint, written atomically, is as it was."""

    exit_status = 1

    def __init__(self, run_dir: Path, error: OSError) -> None:
        if not run_dir.exists():
            what = f"the run directory {run_dir} was deleted while the run ran: stopped"
        elif (run_dir / CHECKPOINT).exists():
            what = (f"writing {run_dir} failed ({error.strerror or error}): stopped; its last checkpoint is "
                    f"intact, go on with resume={run_dir}")  # fmt: skip
        else:
            what = (
                f"writing {run_dir} failed ({error.strerror or error}): stopped before its first checkpoint"
            )
        super().__init__(what)


def _has_rows(run_dir: Path) -> bool:
    metrics = run_dir / "metrics.csv"
    return metrics.exists() and len(metrics.read_text().splitlines()) > 1


def _train_merl(cfg: dict[str, Any], run_dir: Path, ckpt: dict[str, Any] | None, callback: Any) -> Path:
    merl = build(cfg)
    if ckpt is not None:
        merl.restore(ckpt)
    stop = StopOnSignal()
    files = CheckpointCallback(run_dir, cfg["checkpoint_every"], cfg["seed"], cfg["checkpoint"], stop)
    budget = StopAtBudget(cfg["max_seconds"], cfg["stop_at_fitness"])
    callbacks = [
        MetricsCallback(run_dir, hparams=dotted_items(cfg)),
        CallbackList(callback),
        budget,
        files,
        stop,
    ]
    try:
        merl.learn(cfg["generations"] - merl.num_generations, callbacks, progress_bar=cfg["progress"],
                   log_interval=cfg["log_interval"] or None)  # fmt: skip
    finally:
        stop.restore()
    if budget.stopped:
        key = budget.stopped
        print(f"stopped at {key}={cfg[key]} after {merl.num_generations} generations ({merl.wall_time:.0f} s): "
              f"resume={run_dir} {key}=<more> goes on", file=sys.stderr)  # fmt: skip
    if stop.signal is not None and merl.num_generations < cfg["generations"]:
        raise TrainingStopped(run_dir, merl.num_generations - 1, stop.signal)
    return run_dir


def _checked(section: str, values: dict[str, Any], cls: type) -> dict[str, Any]:
    check_keys(section, values, [f.name for f in dataclasses.fields(cls)])
    return values


def parse_cli(argv: Sequence[str]) -> dict[str, Any]:
    """The resolved config for the command line; on resume, the run's saved config with only the
    resumable keys (``generations``, ``progress``, ``checkpoint_every``, ``device``, ...) changed.
    The run's own command line repeated with ``resume=`` is accepted: a key it gives must keep the
    run's value."""
    cfg = compose(argv)
    if cfg.get("resume"):
        saved = Path(cfg["resume"]) / "config.yaml"
        if not saved.exists():
            raise ConfigError(f"resume={cfg['resume']!r}: no config.yaml there, so it is not a run directory")
        resumed = _with_new_keys(_moved_keys(yaml.safe_load(saved.read_text())))
        given = {canonical(item.split("=", 1)[0].lstrip("+~")) for item in argv}
        changeable = given & RESUME_KEYS
        if any(item.startswith("config=") for item in argv):
            given = set(cfg) | set(resumed)  # a whole config given: every key must match
        _check_unchanged(resumed, cfg, given - RESUME_KEYS - {"config"})
        for key in changeable:
            resumed[key] = cfg[key]
        cfg = resumed
    return cfg


#: The sections whose keys added since a run was made take the Python default, which keeps the
#: run's behaviour as it was (an EA or MERL option is added off); today's train.yaml may differ.
NEUTRAL = {"ea": EAConfig, "merl": MERLConfig}
#: Keys whose neutral value is not their section's Python default: a run made before the compiled
#: TD step or distillation existed resumes eagerly, as it ran (compiled and eager steps differ by
#: float rounding).
COMPILED_NEUTRAL = {"dqn": {"compile": False}, "merl": {"distill_compile": False}}


def _with_new_keys(run: dict[str, Any]) -> dict[str, Any]:
    """A saved run config with every key added to erl_sb3 since it was made: an ``ea`` or ``merl``
    key at its neutral Python default (:data:`NEUTRAL`), a key of :data:`COMPILED_NEUTRAL` at its
    value there, any other at today's default."""
    for key, value in compose([]).items():
        if key not in run:
            run[key] = value
        elif key in NEUTRAL:
            neutral = {f.name: f.default for f in dataclasses.fields(NEUTRAL[key])}
            neutral = {k: v for k, v in neutral.items() if k in value} | COMPILED_NEUTRAL.get(key, {})
            run[key] = {**value, **neutral, **run[key]}
        elif key in ("dqn", "rl_only"):
            run[key] = {**value, **COMPILED_NEUTRAL.get(key, {}), **run[key]}
    return run


def _moved_keys(run: dict[str, Any]) -> dict[str, Any]:
    """A saved run config with the keys that have moved since put where they are now."""
    if "ea" in run:
        run["ea"], run["merl"] = moved_to_merl(run["ea"], run.get("merl"))
    for old, new in KEY_ALIASES.items():
        if old in run:
            run[new] = run.pop(old)
    return run


def _check_unchanged(run: dict[str, Any], line: dict[str, Any], keys: set[str]) -> None:
    """Refuse a resume whose command line changes one of the run's values under ``keys``."""
    theirs, ours = dotted_items(run), dotted_items(line)
    changed = sorted(
        k
        for k in set(theirs) | set(ours)
        if any(k == g or k.startswith(f"{g}.") for g in keys) and theirs.get(k) != ours.get(k)
    )
    if changed:
        diffs = "; ".join(
            f"{k}: the run has {theirs.get(k)!r}, the command line {ours.get(k)!r}" for k in changed
        )
        raise ConfigError(f"on resume only {sorted(RESUME_KEYS)} can change; {diffs}")


def validate(cfg: dict[str, Any]) -> None:
    """Build every configured piece once, so a bad value fails before any file is written."""
    check_keys("config", cfg, compose([]).keys())
    EAConfig(**_checked("ea", cfg["ea"], EAConfig))
    if cfg["ea"]["evaluator"] == "ray" and importlib.util.find_spec("ray") is None:
        raise ConfigError("ea.evaluator=ray needs Ray: pip install 'erl-sb3[ray]'")
    merl = MERLConfig(**_checked("merl", cfg["merl"], MERLConfig))
    check_dqn(cfg["dqn"])
    check_dqn(cfg["td3"], "td3")
    learner = make_learner(cfg["merl"]["rl_learner"])
    try:
        variation = make_variation(cfg["merl"]["variation"])
        check_archive_use(variation, merl, cfg["ea"]["archive_share"])
    except ValueError as e:
        raise ConfigError(str(e)) from None
    if cfg["algorithm"] not in ("merl", "dqn", *PEERS):
        raise ConfigError(f"algorithm={cfg['algorithm']!r} is invalid: choose 'merl', 'dqn' (the RL-only "
                          f"baseline) or a BenchMARL peer on domain=vmas ({', '.join(PEERS)})")  # fmt: skip
    if cfg["algorithm"] in PEERS:
        check_peer(cfg)
    if cfg["algorithm"] == "dqn" and cfg.get("resume"):
        raise ConfigError("an RL-only (algorithm=dqn) run cannot resume: rerun it")
    check_keys("rl_only", cfg["rl_only"], RL_ONLY_KEYS)
    domain = make_domain_of(cfg)
    reward = make_reward(cfg["reward"])
    if cfg["algorithm"] == "dqn" and domain.continuous:
        raise ConfigError("algorithm=dqn is the RL-only DQN, for discrete actions; this scenario's actions are "
                          "continuous: train it with algorithm=merl (MultiHeadTD3), or give it actions: "
                          f"{domain.discrete_actions}")  # fmt: skip
    try:
        net = cfg["td3"] if domain.continuous else cfg["dqn"]  # the section the learner is built from
        heading = not domain.continuous and cfg["dqn"]["heading"]  # an actor's heads are headings anyway
        check_domain_use(domain, EAConfig(**cfg["ea"]), merl, reward, heading, net["decentralized"])
        check_model_use(None, domain, learner, variation)
    except ValueError as e:
        raise ConfigError(str(e)) from None
    resolve_device(cfg["device"])
    if cfg["checkpoint"] not in CHECKPOINT_POLICIES:
        choices = "; ".join(f"{k}: {v}" for k, v in CHECKPOINT_POLICIES.items())
        raise ConfigError(f"checkpoint={cfg['checkpoint']!r} is invalid: choose {choices}")
    resolve_threads(cfg["threads"])
    for key, low in (
        ("generations", 1),
        ("checkpoint_every", 1),
        ("seed", 0),
        ("log_interval", 0),
        ("eval_episodes", 0),
    ):
        check_integer(key, cfg[key], low)
    for key, what in zip(STOPS, ("a number of seconds > 0", "a G > 0"), strict=True):
        value = cfg[key]
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int | float) or not value > 0
        ):
            raise ConfigError(f"{key}={value!r} is invalid: expected {what}, or null")


def _parse(argv: list[str]) -> dict[str, Any]:
    cfg = parse_cli(argv)
    validate(cfg)
    if not cfg["print_config"]:
        run_dir = run_directory(cfg)  # refuses to overwrite an existing run
        resume_checkpoint(cfg)  # refuses a missing or damaged checkpoint
        if run_dir.exists():
            with run_lock(run_dir):  # refuses a run that another process writes
                pass
    return cfg


def _run(cfg: dict[str, Any]) -> None:
    if cfg["print_config"]:
        print(to_yaml(cfg), end="")
    else:
        train(cfg)


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, _run, options=lambda: config_help("train", (*GROUPS, *PRESETS)))


if __name__ == "__main__":
    sys.exit(main())
