"""The MERL trainer end to end: outputs, determinism, exact resume, EA-only, errors, signals."""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from erl_sb3 import MultiHeadDQN
from erl_sb3.config import compose
from erl_sb3.dqn.weights import load_policy
from erl_sb3.train import main, parse_cli, train

TINY = [
    "scenario=paper", "ea.population_size=5", "ea.elites=1", "dqn.buffer_size=20000", "dqn.gradient_steps=10",
    "dqn.batch_size=32", "dqn.net_arch=[16]", "scenario.horizon=30", "progress=false", "checkpoint_every=2",
]  # fmt: skip
WALL = {"generation_seconds", "wall_time"}


def run(tmp_path, name, *extra):
    return train(parse_cli([*TINY, f"runs_dir={tmp_path}", f"name={name}", *extra]))


def metrics(run_dir):
    with open(Path(run_dir) / "metrics.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]


def test_three_generation_run_writes_every_output(tmp_path):
    run_dir = run(tmp_path, "r", "generations=3", "reward=l2")
    for name in ("config.yaml", "metrics.csv", "checkpoint.pt", "best_policy.zip", "trajectory.png"):
        assert (run_dir / name).exists(), name
    assert list((run_dir / "tb").glob("events.out.tfevents.*"))
    rows = metrics(run_dir)
    assert [r["generation"] for r in rows] == ["0", "1", "2"]
    assert all(not np.isnan(float(r["dqn_loss"])) for r in rows)
    assert all(not np.isnan(float(r["rl_fitness"])) for r in rows)
    assert int(rows[-1]["buffer_size"]) > int(rows[0]["buffer_size"]) > 0
    model = MultiHeadDQN.load(run_dir / "best_policy.zip")
    actions, _ = model.predict(np.zeros((2, 12), np.float32), deterministic=True)
    assert actions.shape == (2, 4)
    assert model.mopbs_scenario["horizon"] == 30
    best = max(float(r["best_fitness"]) for r in rows)
    assert max(best, max(float(r["rl_fitness"]) for r in rows)) >= best


def test_same_seed_same_metrics(tmp_path):
    a = metrics(run(tmp_path, "a", "generations=3", "seed=5"))
    b = metrics(run(tmp_path, "b", "generations=3", "seed=5"))
    c = metrics(run(tmp_path, "c", "generations=3", "seed=6"))
    assert a == b
    assert a != c


@pytest.mark.parametrize(
    "learner",
    [
        ["merl.rl_learner=clone"],
        ["merl.rl_learner=persistent"],
        # A preset with an override of one of its keys: the resumed run keeps the override.
        ["learner=critic", "reward=events", "merl.variation_share=0.5"],
    ],
    ids=["clone", "persistent", "critic_preset"],
)
def test_resume_gives_the_uninterrupted_metrics(tmp_path, learner):
    straight = metrics(run(tmp_path, "straight", "generations=4", *learner))
    half = run(tmp_path, "half", "generations=2", *learner)
    assert len(metrics(half)) == 2
    assert main([f"resume={half}", "generations=4"]) == 0
    assert metrics(half) == straight


def test_a_run_whose_td_steps_start_compiling_resumes_exactly(tmp_path, monkeypatch):
    """dqn.compile=auto and merl.distill_compile=auto (the defaults) switch to compiled blocks and
    the compiled distillation once the learner has taken COMPILE_AFTER steps: a run stopped before
    the switch and resumed past it ends as the uninterrupted run."""
    import erl_sb3.merl.distill as distill
    from erl_sb3.dqn import td

    monkeypatch.setattr(td, "COMPILE_AFTER", 15)  # 10 steps a generation: compiled from the third
    distilled, original = [], distill._compiled_gradient
    monkeypatch.setattr(distill, "_compiled_gradient", lambda: distilled.append(1) or original())
    compiled = []
    steps = td.StackedTD._linear_steps
    monkeypatch.setattr(
        td.StackedTD, "_linear_steps", lambda self, *a: compiled.append(bool(self.block)) or steps(self, *a)
    )
    learner = (
        "merl.rl_learner=persistent",
        "merl.variation=qfilter",
        "dqn.net_arch=[]",
    )  # linear heads: both written out
    straight = metrics(run(tmp_path, "straight", "generations=4", *learner))
    assert compiled == [False, False, True, True] and distilled  # qfilter compiled past the switch
    half = run(tmp_path, "half", "generations=2", *learner)
    assert main([f"resume={half}", "generations=4"]) == 0
    assert metrics(half) == straight and compiled[4:] == [False, False, True, True]


def test_persistent_learner_is_loaded_with_a_champion_only_once(tmp_path, monkeypatch):
    loads = []
    original = MultiHeadDQN.vector_to_parameters
    monkeypatch.setattr(
        MultiHeadDQN, "vector_to_parameters", lambda self, v: loads.append(1) or original(self, v)
    )
    clone = metrics(run(tmp_path, "clone", "generations=3"))
    assert len(loads) == 3 + 1  # one champion per generation, then the best policy's zip
    loads.clear()
    persistent = metrics(run(tmp_path, "persistent", "generations=3", "merl.rl_learner=persistent"))
    assert len(loads) == 1 + 1
    assert clone[0] == persistent[0] and clone[1:] != persistent[1:]


def test_resume_drops_rows_past_the_checkpoint(tmp_path):
    run_dir = run(tmp_path, "r", "generations=3", "checkpoint_every=100")
    rows = metrics(run_dir)
    # Simulate a crash after a row was written but before its checkpoint: roll the checkpoint back.
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    assert ckpt["generation"] == 3
    with open(run_dir / "metrics.csv", "a") as f:
        f.write("3,9,9,9,9,9,9,9,9,9,9,9\n")
    assert main([f"resume={run_dir}", "generations=4"]) == 0
    resumed = metrics(run_dir)
    assert resumed[:3] == rows and len(resumed) == 4 and resumed[3]["best_fitness"] != "9"


def test_reward_none_takes_no_gradient_step(tmp_path):
    run_dir = run(tmp_path, "ea", "generations=3", "reward=none")
    rows = metrics(run_dir)
    assert all(np.isnan(float(r["dqn_loss"])) and np.isnan(float(r["rl_fitness"])) for r in rows)
    assert all(r["buffer_size"] == "0" for r in rows)
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    assert load_policy(bytes(ckpt["model"].numpy()))._n_updates == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["ea.populaton_size=3"],
            "unknown key 'ea.populaton_size' in config. Did you mean 'ea.population_size'",
        ),
        (["seed=abc"], "seed='abc' has the wrong type: expected int"),
        (["dqn.learning_rate=fast"], "dqn.learning_rate='fast' has the wrong type: expected float"),
        (["scenario=nowhere"], "unknown scenario 'nowhere': valid options are"),
        (["reward=l7"], "unknown reward 'l7'"),
        (["reward.dist_opt=-3"], "dist_opt=-3.0 is out of bounds"),
        (["ea.elites=2000"], "ea.elites=2000 is invalid"),
        (["scenario.speed=0"], "scenario.speed=0 is invalid"),
        (["generations=0"], "generations=0 is invalid"),
        (["seed"], "is not key=value"),
        (["device=gpu0"], "device='gpu0' is invalid"),
    ],
)
def test_bad_config_fails_with_a_clear_message(args, message, capsys, tmp_path):
    assert main([f"runs_dir={tmp_path}", *args]) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing written


def test_print_config(capsys):
    assert main(["print_config=true", "reward=l2"]) == 0
    out = capsys.readouterr().out
    assert "name: l2" in out and "distance_scalar: 10000.0" in out
    # A reward given as module:Class has no config file: its declared defaults stand in for one.
    assert main(["print_config=true", "reward=erl_sb3.rewards.builtin:L1Reward", "reward.scale=500.0"]) == 0
    out = capsys.readouterr().out
    assert "scale: 500.0" in out and "dist_opt: 15000.0" in out
    assert main(["print_config=true", "+reward.scale=500.0"]) == 2  # + only adds new keys
    assert "already exists" in capsys.readouterr().err
    assert main(["print_config=true", "+seed_note=first"]) == 2  # an added key the trainer lacks
    assert "unknown key 'seed_note' in config" in capsys.readouterr().err


def test_existing_run_is_not_overwritten(tmp_path, capsys):
    run(tmp_path, "r", "generations=1")
    assert main([*TINY, f"runs_dir={tmp_path}", "name=r", "generations=1"]) == 2
    assert "resume=" in capsys.readouterr().err


def test_resume_refuses_to_change_the_method(tmp_path, capsys):
    run_dir = run(tmp_path, "r", "generations=1")
    assert main([f"resume={run_dir}", "generations=2", "reward=l2"]) == 2
    err = capsys.readouterr().err
    assert "on resume only" in err and "reward.name: the run has 'l1', the command line 'l2'" in err


def test_resume_accepts_the_runs_own_command_line(tmp_path, capsys):
    args = ["reward=l1", "reward.dist_opt=1.2e4", "ea.population_size=20", "ea.elites=2", "dqn.gradient_steps=2",
            "dqn.batch_size=16", "progress=false", f"runs_dir={tmp_path}", "name=same"]  # fmt: skip
    assert main([*args, "generations=1"]) == 0
    assert main([*args, "generations=2", f"resume={tmp_path / 'same'}"]) == 0
    assert len(metrics(tmp_path / "same")) == 2
    assert main([*args, "ea.elites=3", "generations=3", f"resume={tmp_path / 'same'}"]) == 2
    assert "ea.elites: the run has 2, the command line 3" in capsys.readouterr().err


def test_sigterm_leaves_a_loadable_checkpoint_and_resumes(tmp_path):
    args = [*TINY, f"runs_dir={tmp_path}", "name=sig", "generations=100000", "checkpoint_every=100000"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "erl_sb3.train", *args]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    csv_path = tmp_path / "sig" / "metrics.csv"
    deadline = time.time() + 120
    while time.time() < deadline and (not csv_path.exists() or len(csv_path.read_text().splitlines()) < 3):
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    err, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "stopped by signal 15" in err and "resume=" in err
    ckpt = torch.load(tmp_path / "sig" / "checkpoint.pt", weights_only=True)
    done = ckpt["generation"]
    assert done == len(metrics(tmp_path / "sig")) >= 2
    assert main([f"resume={tmp_path / 'sig'}", f"generations={done + 1}"]) == 0
    assert len(metrics(tmp_path / "sig")) == done + 1


def test_rl_only_baseline_writes_a_run_directory(tmp_path, capsys):
    args = ["algorithm=dqn", "reward=difference", "generations=3", "rl_only.steps_per_generation=100",
            "rl_only.learning_starts=50"]  # fmt: skip
    run_dir = run(tmp_path, "rl", *args)
    rows = metrics(run_dir)
    assert [r["env_steps"] for r in rows] == ["100", "200", "300"]
    best = [float(r["best_fitness"]) for r in rows]
    assert best == sorted(best) and best[-1] == max(float(r["rl_fitness"]) for r in rows)
    model = MultiHeadDQN.load(run_dir / "best_policy.zip")
    assert model.train_trunk  # RL alone trains the whole network
    assert (run_dir / "trajectory.png").exists()
    assert main([f"resume={run_dir}", "generations=4"]) == 2
    assert "cannot resume" in capsys.readouterr().err


def test_the_rl_only_baseline_stops_at_its_wall_time_budget_without_its_evaluations(tmp_path):
    args = ["algorithm=dqn", "reward=difference", "generations=3", "rl_only.steps_per_generation=100",
            "rl_only.learning_starts=50", "eval_episodes=20"]  # fmt: skip
    run_dir = run(tmp_path, "rl", *args, "max_seconds=1e-6")
    (row,) = metrics(run_dir)  # the first generation spent it
    assert row["env_steps"] == "100" and (run_dir / "best_policy.zip").exists()
    with open(run_dir / "metrics.csv", newline="") as f:
        (timed,) = list(csv.DictReader(f))
    assert float(timed["wall_time"]) < float(timed["generation_seconds"])  # the evaluation is left out


def test_evaluate_cli_on_a_run_and_on_another_scenario(tmp_path, capsys):
    from erl_sb3.evaluate import main as evaluate

    run_dir = run(tmp_path, "e", "generations=2")
    capsys.readouterr()  # the training's own summary
    assert evaluate([str(run_dir), "episodes=5"]) == 0
    out = yaml_load(capsys.readouterr().out)
    assert out["episodes"] == 5 and out["max_G"] == 8.0
    assert out["G_min"] <= out["G_mean"] <= out["G_max"]
    assert (run_dir / "best_policy_eval.png").exists()
    assert (
        evaluate(
            [str(run_dir / "best_policy.zip"), "scenario=current", "episodes=3", f"output={tmp_path}/c.png"]
        )
        == 0
    )
    assert (tmp_path / "c.png").exists()
    assert evaluate([str(run_dir), "scenario=random"]) == 2  # random observes task flags and positions
    assert "takes 12 observations" in capsys.readouterr().err
    assert evaluate([str(tmp_path / "nowhere")]) == 2


def test_evaluate_scores_the_scripted_references(tmp_path, capsys):
    """scripted:relay plays the full plan on the paper scenario (G = 8 every episode), the random
    walk keeps its agents near the base without a task, and an unknown name lists the valid ones."""
    from erl_sb3.evaluate import main as evaluate

    assert evaluate(["scripted:relay", "episodes=20", f"output={tmp_path}/relay.png"]) == 0
    relay = yaml_load(capsys.readouterr().out)
    assert relay["G_min"] == relay["G_max"] == relay["max_G"] == 8.0 and relay["tasks_mean"] == 4.0
    assert (tmp_path / "relay.png").exists()
    assert evaluate(["scripted:random", "scenario=scale", "episodes=20", f"output={tmp_path}/r.png"]) == 0
    walk = yaml_load(capsys.readouterr().out)
    assert walk["max_G"] == 16.0 and walk["tasks_mean"] == 0.0 and 6.0 <= walk["G_mean"] <= 8.0
    assert evaluate(["scripted:walk"]) == 2
    assert (
        "choose one of scripted:random, scripted:nearest, scripted:relay, scripted:chain"
        in capsys.readouterr().err
    )


def yaml_load(text):
    import yaml

    return yaml.safe_load(text)


def test_training_stopped_pickles_back_from_a_worker():
    import pickle

    from erl_sb3.train import TrainingStopped

    err = pickle.loads(pickle.dumps(TrainingStopped(Path("runs/x"), 4, 15)))
    assert isinstance(err, KeyboardInterrupt)
    assert (err.run_dir, err.generation, err.signum) == (Path("runs/x"), 4, 15)
    assert "resume=runs/x" in str(err)


def test_resume_without_a_checkpoint_is_refused_and_nothing_is_touched(tmp_path, capsys):
    run_dir = run(tmp_path, "r", "generations=2")
    (run_dir / "checkpoint.pt").unlink()
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    assert main([f"resume={run_dir}", "generations=3"]) == 2
    assert "there is no checkpoint.pt to continue from" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before
    # A new run under that name is refused too: its metrics.csv would be overwritten.
    assert main([*TINY, f"runs_dir={tmp_path}", "name=r", "generations=1"]) == 2
    assert "already holds a run" in capsys.readouterr().err


@pytest.mark.parametrize("damage", [b"", b"not a checkpoint", None])
def test_a_damaged_checkpoint_is_named_and_nothing_is_touched(tmp_path, capsys, damage):
    run_dir = run(tmp_path, "r", "generations=2")
    ckpt = run_dir / "checkpoint.pt"
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2] if damage is None else damage)  # truncated, empty, garbage
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    assert main([f"resume={run_dir}", "generations=3"]) == 2
    err = capsys.readouterr().err
    assert f"{ckpt} cannot be read" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before


def test_a_second_writer_of_one_run_directory_is_refused(tmp_path, capsys):
    from erl_sb3.utils.io import RunLockedError, run_lock

    run_dir = run(tmp_path, "r", "generations=1")
    with run_lock(run_dir):  # this process writes it now
        child = subprocess.run([sys.executable, "-m", "erl_sb3.train", f"resume={run_dir}", "generations=2"],
                               capture_output=True, text=True)  # fmt: skip
        assert child.returncode == 2 and "is being written by another process" in child.stderr
        assert f"pid {os.getpid()}" in child.stderr
    # A lock whose holder died is taken over (the kernel dropped it with the process).
    subprocess.run([sys.executable, "-c", f"import fcntl, os; f = open({str(run_dir / '.lock')!r}, 'a');"
                    "fcntl.flock(f, fcntl.LOCK_EX); os._exit(0)"], check=True)  # fmt: skip
    assert main([f"resume={run_dir}", "generations=2"]) == 0
    with pytest.raises(RunLockedError), run_lock(run_dir), run_lock(run_dir):
        pass


@pytest.mark.slow
def test_sigkill_at_random_moments_then_resume_ends_as_an_uninterrupted_run(tmp_path):
    """Fault injection: SIGKILL a run at random moments (checkpointing every generation, so some kills
    land mid-checkpoint), resume each time, and end with the uninterrupted run's metrics."""
    import random

    args = [*TINY, "generations=40", "checkpoint_every=1", "reward=l2", "dqn.buffer_size=2000"]
    straight = metrics(run(tmp_path, "straight", *args[len(TINY) :]))
    run_dir = tmp_path / "killed"
    rng = random.Random(0)
    kills, mid_checkpoint = 0, 0
    while kills < 4:
        resume = (run_dir / "checkpoint.pt").exists()
        if not resume:
            shutil.rmtree(run_dir, ignore_errors=True)  # killed before its first checkpoint: start again
        cli = [f"resume={run_dir}"] if resume else [*args, f"runs_dir={tmp_path}", "name=killed"]
        proc = subprocess.Popen([sys.executable, "-m", "erl_sb3.train", *cli], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)  # fmt: skip
        rows = len(metrics(run_dir)) if resume else 0
        left = set(run_dir.glob(".checkpoint.pt.*.tmp"))  # temp files an earlier kill left behind
        deadline = time.time() + 120
        while (
            time.time() < deadline
            and proc.poll() is None
            and (not (run_dir / "metrics.csv").exists() or len(metrics(run_dir)) < rows + 2)
        ):
            time.sleep(0.05)
        if kills % 2:  # every other kill waits for a checkpoint being written, and strikes then
            until = time.time() + 10
            while (
                time.time() < until
                and proc.poll() is None
                and not set(run_dir.glob(".checkpoint.pt.*.tmp")) - left
            ):
                time.sleep(0.0005)
        else:
            time.sleep(rng.uniform(0.0, 0.3))
        if proc.poll() is not None:
            break  # it finished first
        proc.kill()
        proc.wait()
        kills += 1
        mid_checkpoint += bool(set(run_dir.glob(".checkpoint.pt.*.tmp")) - left)
    assert kills == 4 and mid_checkpoint >= 1
    assert main([f"resume={run_dir}", "generations=40"]) == 0
    assert metrics(run_dir) == straight
    print(f"{kills} kills, {mid_checkpoint} of them mid-checkpoint")


def test_checkpoint_policy_light_and_delete(tmp_path, capsys):
    keep = run(tmp_path, "keep", "generations=2", "reward=l2")
    light = run(tmp_path, "light", "generations=2", "reward=l2", "checkpoint=light")
    full = torch.load(keep / "checkpoint.pt", weights_only=True)
    slim = torch.load(light / "checkpoint.pt", weights_only=True)
    assert full["replay_buffer"] is not None and slim["replay_buffer"] is None
    assert (light / "checkpoint.pt").stat().st_size < (keep / "checkpoint.pt").stat().st_size
    assert torch.equal(full["population"], slim["population"])  # the EA's state is all there
    with pytest.warns(UserWarning, match="no replay buffer"):
        assert main([f"resume={light}", "generations=3"]) == 0  # goes on, its learner's data restarts
    assert len(metrics(light)) == 3
    gone = run(tmp_path, "gone", "generations=2", "checkpoint=delete")
    assert not (gone / "checkpoint.pt").exists() and (gone / "best_policy.zip").exists()
    assert main([*TINY, f"runs_dir={tmp_path}", "name=bad", "checkpoint=some"]) == 2
    assert "checkpoint='some' is invalid: choose keep" in capsys.readouterr().err


@pytest.mark.parametrize("reward", ["none", "l2"])
@pytest.mark.slow
def test_a_run_sharded_over_ray_actors_matches_the_local_run(tmp_path, ray_cluster, reward):
    """ea.evaluator=ray on a two-node cluster: the same metrics, generation for generation, for
    EA-only and for MERL (whose transitions come back in the local evaluator's order)."""
    args = ["generations=3", f"reward={reward}", "ea.population_size=12", "ea.elites=2", "scenario=random"]
    local = metrics(run(tmp_path, "local", *args))
    sharded = metrics(run(tmp_path, "ray", *args, "ea.evaluator=ray", "ea.actors=2"))
    assert sharded == local and len(local) == 3


def test_max_seconds_stops_a_run_as_a_signal_does_and_a_resume_with_more_goes_on_exactly(tmp_path, capsys):
    from erl_sb3.experiment import run_finished

    straight = metrics(run(tmp_path, "straight", "generations=3", "reward=l2"))
    run_dir = run(tmp_path, "timed", "generations=3", "reward=l2", "max_seconds=1e-6")  # one generation
    assert len(metrics(run_dir)) == 1 and (run_dir / "best_policy.zip").exists()
    assert "stopped at max_seconds=1e-06 after 1 generations" in capsys.readouterr().err
    assert run_finished(run_dir, 3, max_seconds=1e-6) and not run_finished(run_dir, 3)
    train(parse_cli([f"resume={run_dir}", "max_seconds=1e-6"]))
    assert "nothing to do (give max_seconds= above" in capsys.readouterr().err and len(metrics(run_dir)) == 1
    train(parse_cli([f"resume={run_dir}", "max_seconds=null"]))
    assert metrics(run_dir) == straight
    assert main([*TINY, f"runs_dir={tmp_path}", "max_seconds=0"]) == 2
    assert "max_seconds=0 is invalid: expected a number of seconds > 0, or null" in capsys.readouterr().err


def test_stop_at_g_ends_a_run_once_its_best_g_reaches_the_goal(tmp_path, capsys):
    from erl_sb3.experiment import run_finished

    straight = metrics(run(tmp_path, "straight", "generations=4", "reward=none"))
    best = [float(r["best_fitness"]) for r in straight]
    goal = max(best[:2])
    reached_at = next(i for i in range(4) if max(best[: i + 1]) >= goal)
    run_dir = run(tmp_path, "goal", "generations=4", "reward=none", f"stop_at_fitness={goal}")
    assert len(metrics(run_dir)) == reached_at + 1 and (run_dir / "best_policy.zip").exists()
    assert f"stopped at stop_at_fitness={goal}" in capsys.readouterr().err
    assert run_finished(run_dir, 4, stop_at_fitness=goal) and not run_finished(run_dir, 4)
    train(parse_cli([f"resume={run_dir}", f"stop_at_fitness={goal}"]))
    assert "nothing to do" in capsys.readouterr().err and len(metrics(run_dir)) == reached_at + 1
    train(parse_cli([f"resume={run_dir}", "stop_at_fitness=null"]))
    assert metrics(run_dir) == straight
    assert main([*TINY, f"runs_dir={tmp_path}", "stop_at_fitness=0"]) == 2
    assert "stop_at_fitness=0 is invalid: expected a G > 0, or null" in capsys.readouterr().err


def test_homing_start_needs_linear_heads_and_says_so(tmp_path, capsys):
    run_dir = run(tmp_path, "plan", "generations=1", "reward=none", "learner=plan")
    assert len(metrics(run_dir)) == 1
    assert main([*TINY, f"runs_dir={tmp_path}", "learner=plan", "dqn.head_arch=[8]"]) == 2
    assert (
        "ea.init=homing cannot build this network: homing_vector needs linear heads"
        in capsys.readouterr().err
    )


def test_a_run_from_before_a_new_ea_key_resumes_with_that_option_off(tmp_path):
    """train.yaml now starts from random plans (ea.init=homing); a run whose config predates the
    key ran from PyTorch's init, and resumes so (the option's neutral Python default)."""
    straight = metrics(run(tmp_path, "straight", "generations=3", "reward=none", "ea.init=default"))
    run_dir = run(tmp_path, "old", "generations=2", "reward=none", "ea.init=default")
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    del saved["ea"]["init"], saved["ea"]["crossover"], saved["ea"]["archive_share"]
    (run_dir / "config.yaml").write_text(yaml.safe_dump(saved))
    assert compose([])["ea"]["init"] == "homing"
    train(parse_cli([f"resume={run_dir}", "generations=3"]))
    assert yaml.safe_load((run_dir / "config.yaml").read_text())["ea"]["init"] == "default"
    assert metrics(run_dir) == straight


@pytest.mark.parametrize(("section", "key"), [("dqn", "compile"), ("merl", "distill_compile")])
def test_a_run_from_before_a_compiled_path_resumes_eager(section, key):
    """dqn.compile's and merl.distill_compile's train defaults are auto; a saved config without the
    key ran eagerly, and resumes so."""
    from erl_sb3.train import _with_new_keys

    saved = compose([])
    del saved[section][key]
    assert compose([])[section][key] == "auto" and _with_new_keys(saved)[section][key] is False
    kept = _with_new_keys(compose([f"{section}.{key}=true"]))[section][key]
    assert kept is True  # a saved value stays


def test_the_g_named_keys_are_aliases_of_their_domain_neutral_names(tmp_path):
    from erl_sb3.experiment import check_primary

    assert compose(["stop_at_g=5"])["stop_at_fitness"] == 5 and "stop_at_g" not in compose([])
    run_dir = run(tmp_path, "old", "generations=1", "stop_at_g=100")
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    saved["stop_at_g"] = saved.pop("stop_at_fitness")  # a run made before the rename
    (run_dir / "config.yaml").write_text(yaml.safe_dump(saved))
    assert parse_cli([f"resume={run_dir}", "stop_at_g=200"])["stop_at_fitness"] == 200
    old = {"metric": "seconds_to_g", "g": 8, "alternative": "less"}
    primary = check_primary({"primary": old, "methods": {"a": {}, "b": {}}, "baseline": "a"})
    assert (primary["metric"], primary["fitness"]) == ("seconds_to_fitness", 8)
