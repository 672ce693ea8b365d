"""Optuna studies over reward (and EA/DQN) parameters: ``python -m erl_sb3.tune reward=l1 study=NAME``.

Keys of ``configs/tune.yaml`` (study, n_trials, seeds, space, storage, pruner, ...) set the study;
every other ``key=value`` is a train override. The objective is the best G a run reached
(``objective=final``) or its best-so-far curve's mean (``objective=mean``), averaged over ``seeds``;
the score so far after each generation (step = seed index x generations + generation) feeds the
pruner. Storage: an embedded SQLite file ``<runs_dir>/<study>/study.db`` by default (heartbeats, so
a killed worker's trial is retried), ``storage=journal`` for Optuna's journal file, or any RDB URL
(``postgresql://user:pw@host/db``) for many workers on many machines.
"""

from __future__ import annotations

import copy
import logging
import math
import os
import socket
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import optuna
from optuna.storages import RDBStorage, RetryHeartbeatStaleTrialCallback
from optuna.storages.journal import JournalFileBackend, JournalStorage
from optuna.trial import TrialState

from erl_sb3.config import (
    ConfigError,
    check_keys,
    compose,
    config_help,
    dotted_items,
    parse_value,
    set_key,
    to_yaml,
)
from erl_sb3.experiment import seeds_of, settings_changes
from erl_sb3.merl import MERL, MERLCallback
from erl_sb3.rewards import load_reward_class
from erl_sb3.train import train, validate
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.config_files import config_dir, load_mapping, tuning_dir, unknown_key_error
from erl_sb3.utils.io import (
    CURVE_SCORES,
    atomic_save_figure,
    atomic_write_bytes,
    best_so_far,
    curve_score,
    pyplot,
    read_metrics,
)

SPEC_KEYS = {"low", "high", "log", "type", "choices", "step"}


def tune_defaults() -> dict[str, Any]:
    return load_mapping(config_dir() / "tune.yaml")


def split_overrides(argv: Sequence[str]) -> tuple[dict[str, Any], list[str]]:
    """(tune config, train overrides): ``key=value`` items whose key is a tune key go to the study."""
    tune = tune_defaults()
    train_keys = dotted_items(compose([]))
    train_args = []
    for item in argv:
        key = item.split("=", 1)[0]
        if key in tune and "=" in item:
            set_key(tune, key, parse_value(item.split("=", 1)[1]))
            continue
        top = key.lstrip("+~").split(".")[0]
        if "=" in item and top not in {k.split(".")[0] for k in train_keys} and top != "config":
            raise unknown_key_error("tune or train options", key, [*tune, *train_keys])
        train_args.append(item)
    return tune, train_args


def space_options() -> list[str]:
    """The packaged search spaces, ``tuning/<space>.yaml``."""
    return sorted(p.stem for p in tuning_dir().glob("*.yaml"))


def load_space(space: str | None, train_cfg: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The search space {dotted train key: spec}. ``space`` names ``tuning/<space>.yaml`` or a YAML
    path; with none, the reward plugin's declared tuning ranges (so any plugin is tunable)."""
    if space is None:
        cls = load_reward_class(train_cfg["reward"]["name"])
        spec = {
            f"reward.{name}": {"low": p.tune[0], "high": p.tune[1], "log": p.log, "type": p.type.__name__}
            for name, p in cls.params.items()
            if p.tune is not None
        }
        if not spec:
            raise ConfigError(f"reward {cls.name!r} declares no tunable parameters: give space=<file>")
        return spec
    path = Path(space) if space.endswith((".yaml", ".yml")) else tuning_dir() / f"{space}.yaml"
    if not path.exists():
        raise ConfigError(
            f"unknown search space {space!r}: valid options are {space_options()} or a YAML path"
        )
    spec = load_mapping(path)
    for key, entry in spec.items():
        if not isinstance(entry, dict):
            raise ConfigError(
                f"search space {path}: {key} must map to {{low, high[, log, type]}} or {{choices}}"
            )
        check_keys(f"search space entry {key}", entry, SPEC_KEYS)
        # Setting the key in a copy checks that it exists and that the range has its type.
        set_key(copy.deepcopy(train_cfg), key, entry["choices"][0] if "choices" in entry else entry["low"])
    return spec


def suggest(trial: optuna.Trial, space: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """One value per search-space key, as the trial's parameters."""
    values = {}
    for key, s in space.items():
        if "choices" in s:
            values[key] = trial.suggest_categorical(key, s["choices"])
        elif s.get("type", "float") == "int":
            values[key] = trial.suggest_int(key, int(s["low"]), int(s["high"]), log=s.get("log", False))
        else:
            values[key] = trial.suggest_float(key, float(s["low"]), float(s["high"]), log=s.get("log", False))
    return values


def check_storage(url: str | None) -> None:
    """Refuse a storage URL that SQLAlchemy cannot parse or has no driver for, before the study starts."""
    if url in (None, "journal"):
        return
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError

    try:
        make_url(url).get_dialect()
    except (ArgumentError, NoSuchModuleError, ValueError) as e:
        raise ConfigError(
            f"storage={url!r} is invalid ({e}): use journal, null (SQLite in the study folder) or a "
            "database URL such as postgresql://user:pw@host/db"
        ) from e
    except ImportError as e:
        raise ConfigError(f"storage={url!r}: its database driver is not installed ({e})") from e


def make_storage(tune: dict[str, Any], study_dir: Path) -> optuna.storages.BaseStorage:
    url = tune["storage"]
    if url == "journal":
        return JournalStorage(JournalFileBackend(str(study_dir / "journal.log")))
    if url is None:
        url = f"sqlite:///{study_dir / 'study.db'}"
    from sqlalchemy.exc import IntegrityError, OperationalError, ProgrammingError

    engine = {"connect_args": {"timeout": 60}} if url.startswith("sqlite") else None
    for attempt in range(10):
        try:
            return RDBStorage(
                url,
                engine_kwargs=engine,
                heartbeat_interval=tune["heartbeat_interval"],
                grace_period=tune["grace_period"],
                heartbeat_stale_trial_callback=RetryHeartbeatStaleTrialCallback(max_retry=tune["max_retry"]),
            )
        except (IntegrityError, OperationalError, ProgrammingError):
            # Workers started together race to create the schema: the loser retries and finds it.
            # PostgreSQL reports the lost race as DuplicateTable, a ProgrammingError; a real one
            # is raised after the last attempt.
            if attempt == 9:
                raise
            time.sleep(0.5 + attempt * 0.5)
    raise AssertionError("unreachable")


#: sampler name -> Optuna sampler for a seed.
SAMPLERS = {
    "tpe": lambda seed: optuna.samplers.TPESampler(seed=seed),
    "random": lambda seed: optuna.samplers.RandomSampler(seed=seed),
    "cmaes": lambda seed: optuna.samplers.CmaEsSampler(seed=seed),
    "qmc": lambda seed: optuna.samplers.QMCSampler(seed=seed),
}


def make_sampler(name: str, seed: int) -> optuna.samplers.BaseSampler:
    """The study's sampler. QMC is used as it is (its points follow the study's trial count, so
    workers never repeat); the others are reseeded per trial by :class:`TrialSeededSampler`."""
    if name not in SAMPLERS:
        raise ConfigError(f"sampler={name!r} is invalid: choose from {sorted(SAMPLERS)}")
    if name == "cmaes":
        try:
            import cmaes  # noqa: F401 - Optuna's CMA-ES needs it at the first sampled trial
        except ImportError as e:
            raise ConfigError("sampler=cmaes needs the cmaes package: pip install 'erl-sb3[tune]'") from e
    with warnings.catch_warnings():  # QMC and CMA-ES options are marked experimental by Optuna
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return SAMPLERS[name](seed) if name == "qmc" else TrialSeededSampler(seed, name)


class TrialSeededSampler(optuna.samplers.BaseSampler):
    """A sampler whose random stream for trial n is seeded by (``seed``, n). One worker stays
    reproducible, and workers sharing a study do not repeat each other: with one ``TPESampler(seed)``
    per worker, every worker draws the same random start-up trials (Optuna reseeds only its own
    ``n_jobs``)."""

    def __init__(self, seed: int, name: str = "tpe") -> None:
        self.seed, self.name = seed, name
        self._inner = SAMPLERS[name](seed)

    def before_trial(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        trial_seed = int(np.random.SeedSequence([self.seed, trial.number]).generate_state(1)[0])
        self._inner = SAMPLERS[self.name](trial_seed)
        self._inner.before_trial(study, trial)

    def infer_relative_search_space(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> dict:
        return self._inner.infer_relative_search_space(study, trial)

    def sample_relative(
        self, study: optuna.Study, trial: optuna.trial.FrozenTrial, search_space: dict
    ) -> dict:
        return self._inner.sample_relative(study, trial, search_space)

    def sample_independent(
        self, study: optuna.Study, trial: optuna.trial.FrozenTrial, name: str, distribution: Any
    ) -> Any:
        return self._inner.sample_independent(study, trial, name, distribution)

    def after_trial(
        self,
        study: optuna.Study,
        trial: optuna.trial.FrozenTrial,
        state: TrialState,
        values: Sequence[float] | None,
    ) -> None:
        self._inner.after_trial(study, trial, state, values)

    def reseed_rng(self) -> None:
        self._inner.reseed_rng()


PRUNERS = {
    "median": lambda warmup: optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=warmup),
    "halving": lambda warmup: optuna.pruners.SuccessiveHalvingPruner(min_resource=max(warmup, 1)),
    "none": lambda warmup: optuna.pruners.NopPruner(),
}


def _has_heartbeats(study: optuna.Study) -> bool:
    """Whether the study's storage (Optuna wraps an RDB storage in a cache) sends heartbeats."""
    from optuna.storages._heartbeat import is_heartbeat_enabled

    return is_heartbeat_enabled(study._storage)


def worker_id() -> str:
    """``host:pid`` of this worker, recorded on each trial it runs."""
    return f"{socket.gethostname()}:{os.getpid()}"


def fail_dead_workers_trials(study: optuna.Study) -> None:
    """For storages without heartbeats (the journal file): a RUNNING trial whose worker ran on this
    host and is gone is failed and queued again with the same parameters, as the heartbeat storages'
    retry does. (A dead worker on another host cannot be seen from here: use PostgreSQL there.)"""
    host = socket.gethostname()
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        worker = t.user_attrs.get("worker", "")
        if not worker.startswith(f"{host}:") or _alive(int(worker.rsplit(":", 1)[1])):
            continue
        study._storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
        study.enqueue_trial(t.params, user_attrs={"retry_of": t.number})


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def wait_for_slot(study: optuna.Study, trial: optuna.Trial, cap: int) -> bool:
    """Whether this trial may run under the global cap of ``cap`` complete trials. Trials that
    started earlier and still run are waited for, so workers never overshoot nor undershoot."""
    while True:
        if _has_heartbeats(study):
            optuna.storages.fail_stale_trials(study)  # a dead worker's trial must not block the cap
        else:
            fail_dead_workers_trials(study)
        trials = study.get_trials(deepcopy=False)
        complete = sum(t.state == TrialState.COMPLETE for t in trials)
        earlier = sum(t.state == TrialState.RUNNING and t.number < trial.number for t in trials)
        if complete >= cap:
            return False
        if complete + earlier < cap:
            return True
        time.sleep(0.5)


class StudyGaveUp(RuntimeError):
    """A worker reached ``max_failures`` failed trials."""


class Objective:
    """Mean over the seeds of one trial's train runs of their final best G (``objective=final``) or
    of their best-so-far curve's mean over the generations (``objective=mean``: the normalized area
    under the learning curve, which also rewards reaching a G sooner and is less noisy)."""

    def __init__(self, tune: dict[str, Any], train_args: list[str], space: dict[str, dict[str, Any]]) -> None:
        self.tune, self.train_args, self.space = tune, train_args, space

    def __call__(self, trial: optuna.Trial) -> float:
        trial.set_user_attr("worker", worker_id())
        if not wait_for_slot(trial.study, trial, self.tune["n_trials"]):
            trial.set_user_attr("skipped", "the study's trial cap was reached")
            trial.study.stop()
            raise optuna.TrialPruned("trial cap reached")
        try:
            return self._run(trial)
        except optuna.TrialPruned:
            raise
        except Exception as e:  # recorded, so that a worker that gives up can say why
            trial.set_user_attr("error", f"{type(e).__name__}: {e}"[:500])
            raise

    def _run(self, trial: optuna.Trial) -> float:
        params = suggest(trial, self.space)
        trial.set_user_attr("host", socket.gethostname())  # where the run directories below are
        study_dir = Path(self.tune["runs_dir"]) / self.tune["study"]
        scores, run_dirs = [], []
        seeds = list(self.tune["seeds"])
        for i, seed in enumerate(seeds):
            cfg = compose(self.train_args)
            if not any(a.startswith("checkpoint=") for a in self.train_args):
                cfg["checkpoint"] = "light"  # a finished trial drops its replay buffer unless asked
            for key, value in params.items():
                set_key(cfg, key, value)
            cfg.update(seed=seed, progress=False, log_interval=0, runs_dir=str(study_dir),
                       name=f"trial_{trial.number:04d}/seed_{seed}")  # fmt: skip
            validate(cfg)
            generations = cfg["generations"]

            pruning = PruningCallback(trial, i * generations, self.tune["objective"])
            run_dir = train(cfg, callback=pruning)
            if pruning.pruned_at is not None:
                raise optuna.TrialPruned(f"pruned at generation {pruning.pruned_at} of seed {seed}")
            run_dirs.append(str(Path(run_dir).resolve()))  # absolute: workers share one database
            trial.set_user_attr("run_dirs", run_dirs)
            scores.append(run_score(run_dir, self.tune["objective"]))
            trial.set_user_attr("scores", scores)
        return sum(scores) / len(scores)


class PruningCallback(MERLCallback):
    """Reports, at step ``offset + generation``, the score the run would get if it ended there (the
    objective applied to the rows so far), and stops the run when the pruner says so."""

    def __init__(self, trial: optuna.Trial, offset: int, objective: str) -> None:
        self.trial, self.offset, self.objective = trial, offset, objective
        self.rows: list[dict[str, float]] = []
        self.pruned_at: int | None = None

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        self.rows.append(row)
        score = curve_score(best_so_far(self.rows), self.objective)
        if not math.isnan(score):
            self.trial.report(score, step=self.offset + row["generation"])
        if self.trial.should_prune():
            self.pruned_at = row["generation"]
            return False
        return True


def run_score(run_dir: Path, objective: str) -> float:
    """A run's score: the best G it reached (the report's final best G), or that curve's mean."""
    return curve_score(best_so_far(read_metrics(run_dir / "metrics.csv")), objective)


def write_results(study: optuna.Study, tune: dict[str, Any], train_args: list[str], study_dir: Path) -> None:
    """``best.yaml`` (a full train config: ``python -m erl_sb3.train config=best.yaml``) and plots."""
    write_trials_table(study, study_dir / "trials.csv")
    complete = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if not complete:
        return
    best = study.best_trial
    cfg = compose(train_args)
    for key, value in best.params.items():
        set_key(cfg, key, value)
    cfg.update(name=None, resume=None)
    header = f"# best of study {tune['study']!r}: trial {best.number}, objective {tune['objective']} {best.value:.3f}\n"
    atomic_write_bytes(study_dir / "best.yaml", (header + to_yaml(cfg)).encode())
    _plots(study, study_dir, complete)


#: Study attributes that define its problem: a rerun must give the same ones (and the same train
#: settings, run-only keys such as generations, threads and device aside).
DEFINING = ("seeds", "objective", "space")


def describe_study(
    study: optuna.Study, tune: dict[str, Any], train_args: list[str], space: dict[str, dict[str, Any]]
) -> None:
    """Store what the study optimizes in its user attributes (so that a database shared by many
    workers says what each study is) and its metric's name; refuse a rerun that changes them."""
    from erl_sb3 import __version__

    train_cfg = compose(train_args)
    attrs = {
        "train_overrides": list(train_args),
        "train_config": train_cfg,
        "seeds": list(tune["seeds"]),
        "objective": tune["objective"],
        "generations": train_cfg["generations"],
        "space": space,
        "sampler": tune["sampler"],
        "pruner": tune["pruner"],
        "erl_sb3_version": __version__,
    }
    stored = study.user_attrs
    changed = {k: (stored[k], attrs[k]) for k in DEFINING if k in stored and stored[k] != attrs[k]}
    changed.update(settings_changes(stored.get("train_config", train_cfg), train_cfg))
    if changed:
        diffs = "; ".join(f"{k}: the study has {a!r}, this command {b!r}" for k, (a, b) in changed.items())
        raise ConfigError(
            f"study {study.study_name!r} was made for another problem ({diffs}): use a new study name"
        )
    for key, value in attrs.items():
        if stored.get(key) != value:
            study.set_user_attr(key, value)
    if study.metric_names is None:
        study.set_metric_names([f"G ({tune['objective']})"])


def write_trials_table(study: optuna.Study, path: Path) -> None:
    """``trials.csv``: number, state, value, parameters, scores and run directories of every trial
    (the table ``study.trials_dataframe()`` gives with pandas, written without it)."""
    import csv
    import io

    trials = study.get_trials(deepcopy=False)
    params = sorted({k for t in trials for k in t.params})
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["number", "state", "value", *params, "scores", "host", "run_dirs"])
    for t in trials:
        a = t.user_attrs
        writer.writerow([t.number, t.state.name, t.value if t.value is not None else "",
                         *(t.params.get(k, "") for k in params), " ".join(map(str, a.get("scores", []))),
                         a.get("host", ""), " ".join(a.get("run_dirs", []))])  # fmt: skip
    atomic_write_bytes(path, buffer.getvalue().encode())


def _plots(study: optuna.Study, study_dir: Path, complete: list) -> None:
    from optuna.exceptions import ExperimentalWarning
    from optuna.visualization import matplotlib as ovm

    warnings.filterwarnings("ignore", category=ExperimentalWarning)
    warnings.filterwarnings("ignore", message="Target and region quantiles", category=UserWarning)
    plt = pyplot()
    plots = {"history.png": lambda: ovm.plot_optimization_history(study)}
    names = sorted({k for t in complete for k in t.params})
    varied = len({t.value for t in complete}) > 1  # importances and contours of one score say nothing
    if len(names) >= 2 and len(complete) >= 2 and varied:
        plots["importances.png"] = lambda: ovm.plot_param_importances(study)
        pair = (
            ["reward.dist_opt", "reward.scale"]
            if {"reward.dist_opt", "reward.scale"} <= set(names)
            else names[:2]
        )
        plots["contour.png"] = lambda: ovm.plot_contour(study, params=pair)
    for name, make in plots.items():
        try:
            make()
        except (ValueError, RuntimeError) as e:  # e.g. importances of constant values
            print(f"warning: {name} not drawn: {e}", file=sys.stderr)
            plt.close("all")
            continue
        fig = plt.gcf()
        fig.set_size_inches(8, 6)
        fig.tight_layout()
        atomic_save_figure(fig, study_dir / name)
        plt.close("all")


def run_study(argv: Sequence[str]) -> optuna.Study:
    """Check the command line, then run the study."""
    return optimize(prepare(argv))


def prepare(argv: Sequence[str]) -> tuple[dict[str, Any], list[str], dict[str, dict[str, Any]]]:
    """(tune config, train overrides, search space), every one of them checked."""
    tune, train_args = split_overrides(argv)
    if not tune["study"]:
        raise ConfigError("study=NAME is required (the study's name; a rerun with it resumes the study)")
    train_cfg = compose(train_args)
    validate(train_cfg)
    tune["runs_dir"] = train_cfg["runs_dir"]
    space = load_space(tune["space"], train_cfg)
    check_storage(tune["storage"])
    tune["seeds"] = seeds_of(tune)  # the experiments' rule: here a non-empty list of distinct ints
    if tune["pruner"] not in PRUNERS:
        raise ConfigError(f"pruner={tune['pruner']!r} is invalid: choose from {sorted(PRUNERS)}")
    make_sampler(tune["sampler"], tune["sampler_seed"])  # checks the name (and cmaes' presence)
    if tune["objective"] not in CURVE_SCORES:
        raise ConfigError(f"objective={tune['objective']!r} is invalid: choose from {list(CURVE_SCORES)}")
    return tune, train_args, space


class _QuietStop(logging.Filter):
    """Drops Optuna's traceback for a trial that a signal stopped (``TrainingStopped``): that is
    the user's stop, not an error; the command says so in one line."""

    def __init__(self) -> None:
        super().__init__()
        self.stopped = False

    def filter(self, record: logging.LogRecord) -> bool:
        from erl_sb3.train import TrainingStopped

        if record.exc_info and isinstance(record.exc_info[1], TrainingStopped):
            self.stopped = True
            return False
        return not (self.stopped and "failed with value None" in record.getMessage())


_QUIET = _QuietStop()


def optimize(prepared: tuple[dict[str, Any], list[str], dict[str, dict[str, Any]]]) -> optuna.Study:
    """Create or resume the study and run trials until ``n_trials`` are complete."""
    tune, train_args, space = prepared
    study_dir = Path(tune["runs_dir"]) / tune["study"]
    study_dir.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    _QUIET.stopped = False
    for handler in logging.getLogger("optuna").handlers:  # records from optuna.* meet these handlers
        handler.addFilter(_QUIET)  # once: a filter already there is not added again
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    study = optuna.create_study(
        study_name=tune["study"],
        storage=make_storage(tune, study_dir),
        sampler=make_sampler(tune["sampler"], tune["sampler_seed"]),
        pruner=PRUNERS[tune["pruner"]](tune["pruner_warmup"]),
        direction="maximize",
        load_if_exists=True,
    )
    describe_study(study, tune, train_args, space)
    if not _has_heartbeats(study):
        fail_dead_workers_trials(study)  # before the first trial, so that the retry is taken first
    cap = optuna.study.MaxTrialsCallback(tune["n_trials"], states=(TrialState.COMPLETE,))
    objective = Objective(tune, train_args, space)
    failed: list[optuna.trial.FrozenTrial] = []
    while len(failed) < tune["max_failures"]:
        trials = study.get_trials(deepcopy=False)
        remaining = tune["n_trials"] - sum(t.state == TrialState.COMPLETE for t in trials)
        if remaining <= 0:
            break
        before = {t.number for t in trials}
        # A failing trial (an exception, a NaN) is recorded as FAIL and the study goes on.
        budget = min(remaining, tune["max_failures"] - len(failed))  # never past the failure limit
        study.optimize(objective, n_trials=budget, callbacks=[cap], catch=(Exception,),
                       show_progress_bar=tune["progress"])  # fmt: skip
        new = [t for t in study.get_trials(deepcopy=False) if t.number not in before]
        failed += [t for t in new if t.state == TrialState.FAIL]
        if any(t.user_attrs.get("skipped") for t in new):
            break
    write_results(study, tune, train_args, study_dir)
    if len(failed) >= tune["max_failures"]:
        errors = sorted({t.user_attrs.get("error", "no error recorded (a NaN score?)") for t in failed})
        raise StudyGaveUp(
            f"this worker gave up after {len(failed)} failed trials (max_failures={tune['max_failures']}); "
            f"their errors: {errors}"
        )
    return study


def _run(prepared: tuple[dict[str, Any], list[str], dict[str, dict[str, Any]]]) -> int:
    try:
        study = optimize(prepared)
    except StudyGaveUp as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    complete = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if complete:
        print(f"{len(complete)} complete trials; best {study.best_value:.3f} with {study.best_params}")


def _help() -> str:
    return (
        f"{config_help('tune')}\n\nspace=<option>: {', '.join(space_options())}, or a YAML file\n\n"
        "Every other key=value is a train override: python -m erl_sb3.train --help lists them."
    )


def main(argv: Sequence[str] | None = None) -> int:
    # A signal-stopped run fails its trial (never completes it with a partial score).
    stopped = "study stopped by a signal: the running trial is recorded as failed; rerun the same command to continue the study"
    return run_cli(__doc__, argv, prepare, _run, stopped=stopped, options=_help)


if __name__ == "__main__":
    sys.exit(main())
