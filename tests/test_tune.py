"""Optuna studies: end to end, resume, a global cap shared by two workers, retries, failing plugins."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import optuna
import pytest
import yaml
from optuna.trial import TrialState

from erl_sb3.train import parse_cli
from erl_sb3.tune import load_space, main, run_score, run_study
from erl_sb3.utils.io import read_metrics

TINY = ["generations=2", "ea.population_size=4", "ea.elites=1", "dqn.gradient_steps=5", "dqn.buffer_size=10000",
        "dqn.batch_size=32", "dqn.net_arch=[8]", "ea.init=default", "dqn.heading=false", "scenario.horizon=20",
        "progress=false"]  # fmt: skip


def states(study):
    return [t.state for t in study.get_trials(deepcopy=False)]


def test_tiny_study_end_to_end_and_resume(tmp_path):
    args = [*TINY, f"runs_dir={tmp_path}", "study=s", "n_trials=3", "seeds=[0,1]", "reward=l1"]
    study = run_study(args)
    assert states(study).count(TrialState.COMPLETE) == 3
    best = study.best_trial
    assert set(best.params) == {"reward.dist_opt", "reward.scale"}
    assert len(best.user_attrs["scores"]) == 2 and len(best.user_attrs["run_dirs"]) == 2
    assert best.value == pytest.approx(sum(best.user_attrs["scores"]) / 2)
    for d in best.user_attrs["run_dirs"]:
        assert (tmp_path / "s" / d.split("/s/")[-1] / "metrics.csv").exists()
    # 2 generations x 2 seeds of intermediate values for the pruner.
    assert sorted(best.intermediate_values) == [0, 1, 2, 3]
    for name in ("best.yaml", "history.png"):
        assert (tmp_path / "s" / name).exists(), name
    # Importances and a contour only when the scores differ: of one score they say nothing.
    varied = len({t.value for t in study.trials if t.state == TrialState.COMPLETE}) > 1
    for name in ("importances.png", "contour.png"):
        assert (tmp_path / "s" / name).exists() == varied, name
    cfg = yaml.safe_load((tmp_path / "s" / "best.yaml").read_text())
    assert cfg["reward"]["dist_opt"] == best.params["reward.dist_opt"]
    # best.yaml is a config the trainer takes as it is.
    resolved = parse_cli([f"config={tmp_path / 's' / 'best.yaml'}", "generations=1"])
    assert resolved["reward"]["scale"] == best.params["reward.scale"] and resolved["generations"] == 1
    # A rerun with the same study name resumes it: the count grows to the new cap.
    study = run_study([*args[:-3], "study=s", "n_trials=5", "seeds=[0,1]", "reward=l1"])
    assert states(study).count(TrialState.COMPLETE) == 5
    # The study describes itself, for whoever opens the shared database.
    attrs = study.user_attrs
    assert attrs["seeds"] == [0, 1] and attrs["objective"] == "final" and attrs["generations"] == 2
    assert attrs["train_overrides"] == [
        *TINY[:-1],
        f"runs_dir={tmp_path}",
        "reward=l1",
    ]  # progress: a tune key
    assert attrs["sampler"] == "tpe" and attrs["erl_sb3_version"] and set(attrs["space"]) == set(best.params)
    assert study.metric_names == ["G (final)"]
    for t in study.trials:
        assert t.user_attrs["host"] and all(Path(d).is_absolute() for d in t.user_attrs["run_dirs"])
    table = (tmp_path / "s" / "trials.csv").read_text().splitlines()
    assert (
        table[0] == "number,state,value,reward.dist_opt,reward.scale,scores,host,run_dirs" and len(table) == 6
    )
    pandas = pytest.importorskip("pandas")
    frame = study.trials_dataframe()
    assert isinstance(frame, pandas.DataFrame) and len(frame) == 5 and "user_attrs_run_dirs" in frame
    # A rerun that changes what the study optimizes is refused, naming the change.
    with pytest.raises(
        ValueError, match=r"made for another problem \(seeds: the study has \[0, 1\], this command \[0, 2\]"
    ):
        run_study([*args[:-3], "study=s", "n_trials=6", "seeds=[0,2]", "reward=l1"])


@pytest.mark.parametrize("sampler", ["random", "qmc"])
def test_selectable_samplers(tmp_path, sampler):
    args = [*TINY, f"runs_dir={tmp_path}", "study=x", "n_trials=2", "seeds=[0]", f"sampler={sampler}"]
    study = run_study(args)
    assert states(study).count(TrialState.COMPLETE) == 2 and study.user_attrs["sampler"] == sampler
    assert main([*args, "sampler=nope"]) == 2


def test_objective_mean_scores_the_best_so_far_curve(tmp_path):
    # Seed 5 at this size improves within 3 generations (G 0, 1, 1), so the curve is not flat.
    args = [*TINY, f"runs_dir={tmp_path}", "study=m", "n_trials=1", "seeds=[5]", "reward=l1",
            "objective=mean", "generations=3", "scenario.horizon=100", "ea.population_size=8"]  # fmt: skip
    trial = run_study(args).best_trial
    rows = read_metrics(Path(trial.user_attrs["run_dirs"][0]) / "metrics.csv")
    curve = np.maximum.accumulate([float(r["best_fitness"]) for r in rows])
    assert len(curve) == 3 and curve[0] < curve[-1] and trial.value == pytest.approx(curve.mean())
    # The pruner sees the score so far: the running mean of the best-so-far curve.
    running = [curve[: g + 1].mean() for g in range(3)]
    assert [trial.intermediate_values[g] for g in range(3)] == pytest.approx(running)
    assert run_score(Path(trial.user_attrs["run_dirs"][0]), "final") == curve[-1]


def test_same_sampler_seed_same_suggestions(tmp_path):
    def params(study):
        args = [*TINY, f"runs_dir={tmp_path}", f"study={study}", "n_trials=2", "seeds=[0]", "generations=1"]
        return [t.params for t in run_study(args).get_trials()]

    first = params("a")
    assert first == params("b") and first[0] != first[1]


def test_space_defaults_to_the_plugins_declared_ranges():
    cfg = parse_cli(["reward=l2"])
    assert load_space(None, cfg) == {
        "reward.distance_scalar": {"low": 1000.0, "high": 50000.0, "log": True, "type": "float"}
    }
    space = load_space("merl", parse_cli([]))
    assert "ea.population_size" in space and space["ea.population_size"]["type"] == "int"


def test_bad_space_and_missing_study_name(tmp_path, capsys):
    assert main([f"runs_dir={tmp_path}", "study=x", "space=nowhere"]) == 2
    assert "unknown search space 'nowhere'" in capsys.readouterr().err
    assert main([f"runs_dir={tmp_path}"]) == 2
    assert "study=NAME is required" in capsys.readouterr().err
    assert main([f"runs_dir={tmp_path}", "study=x", "reward=none"]) == 2
    assert "declares no tunable parameters" in capsys.readouterr().err
    assert main([f"runs_dir={tmp_path}", "study=x", "reward=l1", "objective=auc"]) == 2
    assert "objective='auc' is invalid: choose from ['final', 'mean']" in capsys.readouterr().err


def worker(tmp_path, storage, study="w", n_trials=4, extra=()):
    args = [*TINY, f"runs_dir={tmp_path}", f"study={study}", f"n_trials={n_trials}", "seeds=[0]",
            f"storage={storage}", *extra]  # fmt: skip
    return subprocess.Popen([sys.executable, "-m", "erl_sb3.tune", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)  # fmt: skip


def two_workers_reach_exactly_the_cap(tmp_path, storage_arg, storage):
    procs = [worker(tmp_path, storage_arg), worker(tmp_path, storage_arg)]
    for p in procs:
        out, _ = p.communicate(timeout=300)
        assert p.returncode == 0, out
    study = optuna.load_study(study_name="w", storage=storage)
    trials = study.get_trials(deepcopy=False)
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 4
    assert not [t for t in trials if t.state in (TrialState.RUNNING, TrialState.FAIL)]
    assert len({t.number for t in complete}) == 4  # none duplicated
    # Workers do not repeat each other's suggestions (each trial has its own random stream).
    assert len({tuple(sorted(t.params.items())) for t in complete}) == 4
    assert all("run_dirs" in t.user_attrs for t in complete)  # none lost


@pytest.mark.slow
def test_two_workers_on_one_journal_file(tmp_path):
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    (tmp_path / "w").mkdir()
    storage = JournalStorage(JournalFileBackend(str(tmp_path / "w" / "journal.log")))
    two_workers_reach_exactly_the_cap(tmp_path, "journal", storage)


@pytest.mark.slow
def test_two_workers_on_the_default_sqlite_file(tmp_path):
    two_workers_reach_exactly_the_cap(tmp_path, "null", f"sqlite:///{tmp_path / 'w' / 'study.db'}")


@pytest.mark.slow
def test_two_workers_on_postgresql(tmp_path, postgres_url):
    import psycopg

    conn = psycopg.connect(postgres_url, autocommit=True)
    name = f"erl_sb3_test_{os.getpid()}"
    with conn.cursor() as cur:
        cur.execute(f"DROP DATABASE IF EXISTS {name}")
        cur.execute(f"CREATE DATABASE {name}")
    url = postgres_url.rsplit("/", 1)[0] + f"/{name}"
    try:
        two_workers_reach_exactly_the_cap(tmp_path, url, url)
    finally:
        with conn.cursor() as cur:
            cur.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")
        conn.close()


def test_killed_workers_trial_is_retried(tmp_path):
    storage = f"sqlite:///{tmp_path / 'k' / 'study.db'}"
    slow = worker(tmp_path, "null", study="k", n_trials=1,
                  extra=["generations=100000", "heartbeat_interval=1", "grace_period=2"])  # fmt: skip
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            # Running with its parameters drawn: the worker is training, past its wait for a slot.
            running = [t for t in optuna.load_study(study_name="k", storage=storage).trials
                       if t.state == TrialState.RUNNING and t.params]  # fmt: skip
            if running:
                break
        except (KeyError, Exception):  # the study does not exist yet
            pass
        time.sleep(0.3)
    slow.send_signal(signal.SIGKILL)
    slow.wait()
    time.sleep(3)  # past the grace period: the trial is stale
    study = run_study([*TINY, f"runs_dir={tmp_path}", "study=k", "n_trials=1", "seeds=[0]",
                       "heartbeat_interval=1", "grace_period=2"])  # fmt: skip
    trials = study.get_trials(deepcopy=False)
    assert trials[0].state == TrialState.FAIL
    retried = [t for t in trials if t.system_attrs.get("failed_trial") == trials[0].number]
    assert len(retried) == 1 and retried[0].state == TrialState.COMPLETE
    assert retried[0].params == trials[0].params


PLUGIN = """
import torch
from erl_sb3.rewards import Param, RewardFunction

class Flaky(RewardFunction):
    params = {"weight": Param(0.5, low=0.0, high=1.0, tune=(0.0, 1.0))}

    def compute(self, sim, prev, actions, state):
        value = float("nan") if self.weight > 0.5 else self.weight
        return torch.full(state.alive.shape, value)
"""


def test_a_plugin_yielding_nan_fails_its_trial_not_the_study(tmp_path, monkeypatch):
    (tmp_path / "tune_flaky.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    study = run_study([*TINY, f"runs_dir={tmp_path}", "study=n", "n_trials=3", "seeds=[0]",
                       "reward=tune_flaky:Flaky", "pruner=none"])  # fmt: skip
    trials = study.get_trials(deepcopy=False)
    failed = [t for t in trials if t.state == TrialState.FAIL]
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert failed and all(t.params["reward.weight"] > 0.5 for t in failed)
    assert len(complete) == 3 and all(t.params["reward.weight"] <= 0.5 for t in complete)


def test_sigterm_stops_the_study_without_completing_a_partial_trial(tmp_path):
    storage = f"sqlite:///{tmp_path / 't' / 'study.db'}"
    proc = worker(tmp_path, "null", study="t", n_trials=3, extra=["generations=100000"])
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            study = optuna.load_study(study_name="t", storage=storage)
            trial = next((t for t in study.trials if t.state == TrialState.RUNNING), None)
            if trial is not None and trial.intermediate_values:
                break
        except (KeyError, Exception):  # the study does not exist yet
            pass
        time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, out
    assert "study stopped by a signal: the running trial is recorded as failed" in out
    assert (
        "Traceback" not in out and "resume=" not in out
    )  # a stop, not an error; the study is rerun, not a trial
    trials = optuna.load_study(study_name="t", storage=storage).trials
    assert [t.state for t in trials] == [TrialState.FAIL]


BROKEN = """
from erl_sb3.rewards import Param, RewardFunction

class Broken(RewardFunction):
    params = {"weight": Param(0.5, low=0.0, high=1.0, tune=(0.0, 1.0))}

    def compute(self, sim, prev, actions, state):
        raise RuntimeError("this plugin is broken")
"""


def test_a_worker_whose_trials_all_fail_gives_up_loudly(tmp_path, monkeypatch, capsys):
    from erl_sb3.tune import main

    (tmp_path / "tune_broken.py").write_text(textwrap.dedent(BROKEN))
    monkeypatch.syspath_prepend(str(tmp_path))
    args = [*TINY, f"runs_dir={tmp_path}", "study=b", "n_trials=8", "seeds=[0]", "reward=tune_broken:Broken",
            "pruner=none", "max_failures=3"]  # fmt: skip
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "gave up after 3 failed trials (max_failures=3)" in err
    assert "RuntimeError: this plugin is broken" in err
    study = optuna.load_study(study_name="b", storage=f"sqlite:///{tmp_path / 'b' / 'study.db'}")
    assert [t.state for t in study.get_trials(deepcopy=False)] == [TrialState.FAIL] * 3  # no more than that


@pytest.mark.parametrize(
    ("arg", "message"),
    [("seeds=[]", "seeds=[] is invalid"), ("storage=foo://", "storage='foo://' is invalid")],
)
def test_bad_study_values_are_refused_before_the_study(tmp_path, capsys, arg, message):
    from erl_sb3.tune import main

    assert main([*TINY, f"runs_dir={tmp_path}", "study=s", arg]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("values", [[1.0, 2.0, 3.0, 2.5], [2.0, 2.0, 2.0, 2.0]])
def test_importances_and_contour_only_for_scores_that_differ(tmp_path, values):
    from erl_sb3.tune import _plots

    study = optuna.create_study(direction="maximize")
    for i, v in enumerate(values):
        study.enqueue_trial({"a": float(i), "b": float(3 - i)})
        study.optimize(
            lambda t, v=v: t.suggest_float("a", 0, 3) * 0 + t.suggest_float("b", 0, 3) * 0 + v, n_trials=1
        )
    _plots(study, tmp_path, study.trials)
    assert (tmp_path / "history.png").exists()
    for name in ("importances.png", "contour.png"):
        assert (tmp_path / name).exists() == (len(set(values)) > 1), name


def test_a_killed_workers_trial_on_journal_storage_is_failed_and_retried(tmp_path):
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    slow = worker(tmp_path, "journal", study="j", n_trials=1, extra=["generations=100000"])
    journal = tmp_path / "j" / "journal.log"
    deadline = time.time() + 120
    while time.time() < deadline:
        if journal.exists():
            storage = JournalStorage(JournalFileBackend(str(journal)))
            try:
                # "host" is set once every parameter is suggested: killed earlier, the trial would
                # hold only some, and its retry would draw the rest anew.
                running = [t for t in optuna.load_study(study_name="j", storage=storage).trials
                           if t.state == TrialState.RUNNING and "host" in t.user_attrs]  # fmt: skip
            except KeyError:  # the study does not exist yet
                running = []
            if running:
                break
        time.sleep(0.3)
    slow.send_signal(signal.SIGKILL)
    slow.wait()
    # Without heartbeats this rerun used to wait forever for the dead worker's RUNNING trial.
    rerun = worker(tmp_path, "journal", study="j", n_trials=1)
    out, _ = rerun.communicate(timeout=240)
    assert rerun.returncode == 0, out
    trials = optuna.load_study(
        study_name="j", storage=JournalStorage(JournalFileBackend(str(journal)))
    ).trials
    assert trials[0].state == TrialState.FAIL
    retried = [t for t in trials if t.user_attrs.get("retry_of") == trials[0].number]
    assert len(retried) == 1 and retried[0].state == TrialState.COMPLETE
    assert retried[0].params == trials[0].params
    assert not [t for t in trials if t.state == TrialState.RUNNING]


def test_a_rerun_that_changes_a_train_setting_is_refused_but_run_only_keys_may_change(tmp_path):
    args = [*TINY, f"runs_dir={tmp_path}", "study=c", "n_trials=1", "seeds=[0]"]
    run_study(args)
    assert (
        run_study([*args[:-2], "n_trials=2", "seeds=[0]", "generations=3", "threads=1"]).user_attrs[
            "generations"
        ]
        == 3
    )
    with pytest.raises(
        ValueError, match=r"made for another problem \(ea.elites: the study has 1, this command 2\)"
    ):
        run_study([*args, "ea.elites=2"])
