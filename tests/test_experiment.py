"""Experiment runner and report: statistics against direct computations, skipping, resuming, Ray."""

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy import stats

from erl_sb3.config import ConfigError
from erl_sb3.experiment import (
    STOPPED_EXIT,
    ExperimentStopped,
    cell_result,
    load_experiment,
    main,
    make_cells,
    run_experiment,
    seeds_of,
)
from erl_sb3.merl.callbacks import METRICS
from erl_sb3.report import final_table, load_curves, load_runs, report
from erl_sb3.utils.config_files import config_dir
from erl_sb3.utils.io import read_metrics

TINY = {"ea.population_size": 4, "ea.elites": 1, "dqn.gradient_steps": 5, "dqn.buffer_size": 10000, "dqn.batch_size": 32,
        "dqn.net_arch": [8], "scenario.horizon": 20, "ea.init": "default"}  # fmt: skip
METHODS = "methods={ea_only: {reward: none}, merl_l1: {reward: l1}}"


def tiny_experiment(tmp_path, *extra):
    train = "train={" + ", ".join(f"{k}: {v}" for k, v in TINY.items()) + "}"
    return load_experiment(["experiment=paper", "seeds=2", "generations=2", f"runs_dir={tmp_path}",
                            "workers=2", "progress=false", train, METHODS, *extra])  # fmt: skip


def write_cell(root, method, seed, best):
    d = root / method / f"seed_{seed}"
    d.mkdir(parents=True)
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=METRICS)
        w.writeheader()
        for g, b in enumerate(best):
            w.writerow({k: 0 for k in METRICS} | {"generation": g, "best_fitness": b})


def test_report_statistics_equal_direct_computations(tmp_path):
    finals = {"ea_only": [3.0, 4.0, 4.0, 2.0, 5.0], "merl_l1": [4.0, 6.0, 5.0, 5.0, 7.0]}
    for method, values in finals.items():
        for seed, v in enumerate(values):
            # best_fitness dips after the peak: the report uses the best so far
            write_cell(tmp_path, method, seed, [1.0, v, v - 1.0])
    (tmp_path / "experiment.yaml").write_text("name: fixture\nbaseline: ea_only\n")
    curves = load_curves(tmp_path)
    assert curves["ea_only"][0].tolist() == [1.0, 3.0, 3.0]
    rows = {r["method"]: r for r in final_table(load_runs(tmp_path), "ea_only")}
    for method, values in finals.items():
        x = np.array(values)
        r = rows[method]
        assert r["runs"] == 5 and r["mean"] == pytest.approx(x.mean())
        assert r["se"] == pytest.approx(np.sqrt(((x - x.mean()) ** 2).sum() / 4) / np.sqrt(5))
        middle = np.sort(x)[1:4]  # 25% trimmed from each end of 5 runs: 1.25 -> 1 run each side
        assert r["iqm"] == pytest.approx(middle.mean())
        assert r["iqm_ci_low"] <= r["iqm"] <= r["iqm_ci_high"]
        rng = np.random.default_rng(1)
        boot = [stats.trim_mean(rng.choice(x, len(x)), 0.25) for _ in range(4000)]
        assert r["iqm_ci_low"] == pytest.approx(np.quantile(boot, 0.025), abs=0.35)
        assert r["iqm_ci_high"] == pytest.approx(np.quantile(boot, 0.975), abs=0.35)
    a, b = np.array(finals["merl_l1"]), np.array(finals["ea_only"])
    va, vb = a.var(ddof=1) / 5, b.var(ddof=1) / 5
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / 4 + vb**2 / 4)
    assert rows["merl_l1"]["welch_p_vs_baseline"] == pytest.approx(2 * stats.t.sf(abs(t), df))
    assert rows["merl_l1"]["change_vs_baseline_pct"] == pytest.approx(100 * (a.mean() - b.mean()) / b.mean())
    assert math.isnan(rows["ea_only"]["welch_p_vs_baseline"])
    # The area under each best-so-far curve [1, v, v]: its mean (1 + 2v) / 3, and Welch's p on those.
    area = {m: (1 + 2 * np.array(v)) / 3 for m, v in finals.items()}
    assert rows["merl_l1"]["curve_mean"] == pytest.approx(area["merl_l1"].mean())
    p_area = stats.ttest_ind(area["merl_l1"], area["ea_only"], equal_var=False).pvalue
    assert rows["merl_l1"]["curve_mean_welch_p"] == pytest.approx(p_area)
    assert math.isnan(rows["ea_only"]["curve_mean_welch_p"])
    out = report(tmp_path)
    assert (out / "training_curves.png").read_bytes()[:4] == b"\x89PNG"
    md = (out / "final_scores.md").read_text()
    assert "| merl_l1 | 5 | 5.4 |" in md
    with open(out / "final_scores.csv") as f:
        assert [r["method"] for r in csv.DictReader(f)] == ["ea_only", "merl_l1"]


@pytest.mark.slow
def test_experiment_end_to_end_skips_finished_and_resumes_stopped(tmp_path):
    results = run_experiment(tiny_experiment(tmp_path))
    assert sorted(results) == [
        ("ea_only", 0, "ran"),
        ("ea_only", 1, "ran"),
        ("merl_l1", 0, "ran"),
        ("merl_l1", 1, "ran"),
    ]
    root = tmp_path / "paper"
    metrics = root / "merl_l1" / "seed_0" / "metrics.csv"
    before = metrics.read_bytes(), metrics.stat().st_mtime_ns
    assert all(s == "skipped" for *_, s in run_experiment(tiny_experiment(tmp_path)))
    assert (metrics.read_bytes(), metrics.stat().st_mtime_ns) == before
    # More generations: the cells are stopped runs now, and resume from their checkpoints.
    results = run_experiment(tiny_experiment(tmp_path, "generations=3"))
    assert all(s == "resumed" for *_, s in results)
    with open(metrics) as f:
        assert [r["generation"] for r in csv.DictReader(f)] == ["0", "1", "2"]
    out = report(root)
    for name in (
        "training_curves.png",
        "wall_time_curves.png",
        "final_scores.md",
        "trajectory_ea_only.png",
        "trajectory_merl_l1.png",
    ):
        assert (out / name).exists(), name
    # The hand-written references on the cells' scenario, and each method's share of the best plan.
    with open(out / "references.csv") as f:
        refs = {r["policy"]: r for r in csv.DictReader(f)}
    assert list(refs) == [
        "random walk",
        "nearest-task chain",
        "relay chain",
        "chains for any N",
        "hold position",
        "ea_only",
        "merl_l1",
    ]
    assert float(refs["hold position"]["mean_G"]) == 4.0
    best = max(
        float(refs[p]["mean_G"])
        for p in ("random walk", "nearest-task chain", "relay chain", "chains for any N")
    )
    for method in ("ea_only", "merl_l1"):
        row = refs[method]
        assert float(row["share_of_best_scripted"]) == pytest.approx(float(row["mean_G"]) / best)
    assert "## Beside the hand-written references" in (out / "summary.md").read_text()


def test_heldout_evaluation_beside_the_references_and_the_per_episode_limit(tmp_path):
    """The held-out table holds the random walk and the scripted plans on the same episodes, each
    row's share of the best of those, and, with ``evaluate.bounds``, its share of the gap from the
    random walk to the clairvoyant lower bound; bounds of other episodes are refused."""
    from erl_sb3.bounds import main as bounds

    limit = tmp_path / "bounds"
    assert bounds(["scenario=random", "episodes=20", "seed=99", "seconds=0", f"out={limit}"]) == 0
    cfg = tiny_experiment(tmp_path, "seeds=1", "methods={ea_only: {reward: none, scenario: random}}",
                          f"evaluate={{scenario: random, episodes: 20, seed: 99, bounds: {limit}}}")  # fmt: skip
    run_experiment(cfg)
    out = report(tmp_path / "paper")
    with open(out / "heldout.csv") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"ea_only", "random_policy", "nearest-task chain", "relay chain", "chains for any N"}
    assert int(rows["ea_only"]["episodes"]) == 20
    assert float(rows["random_policy"]["minus_random"]) == 0.0
    best = max(float(rows[p]["mean"]) for p in ("nearest-task chain", "relay chain", "chains for any N"))
    assert float(rows["ea_only"]["share_of_best_scripted"]) == pytest.approx(
        float(rows["ea_only"]["mean"]) / best
    )
    with open(limit / "bounds.csv") as f:
        clairvoyant = np.mean([float(r["clairvoyant"]) for r in csv.DictReader(f)])
    assert clairvoyant == pytest.approx(float(rows["chains for any N"]["mean"]))  # no search: the chains' G
    assert float(rows["random_policy"]["share_of_gap"]) == 0.0
    assert float(rows["chains for any N"]["share_of_gap"]) == pytest.approx(1.0)
    assert "clairvoyant lower bound" in (out / "heldout.md").read_text()
    assert (out / "heldout.png").exists()
    assert bounds(["scenario=random", "episodes=5", "seed=99", "seconds=0", f"out={limit}"]) == 0
    with pytest.raises(ValueError, match="holds bounds on 5 episodes of seed 99"):
        report(tmp_path / "paper")


def test_heldout_metric_is_each_cells_own_evaluation_and_can_be_the_primary_test(tmp_path):
    evaluate = "evaluate={scenario: random, episodes: 6, seed: 99, shifted: random_sorted}"
    methods = "methods={ea_only: {reward: none, scenario: random}, merl_l1: {reward: l1, scenario: random}}"
    primary = "primary={metric: heldout, test: welch, alternative: greater}"
    run_experiment(tiny_experiment(tmp_path, methods, evaluate, primary))
    root = tmp_path / "paper"
    out = report(root)
    with open(out / "heldout_seeds.csv") as f:
        cells = {(r["method"], int(r["seed"])): float(r["mean"]) for r in csv.DictReader(f)}
    assert sorted(cells) == [("ea_only", 0), ("ea_only", 1), ("merl_l1", 0), ("merl_l1", 1)]
    from erl_sb3.domains.mopbs import MOPBSSimulator, make_scenario
    from erl_sb3.dqn import MultiHeadDQN
    from erl_sb3.ea import PopulationEvaluator

    sim = MOPBSSimulator(make_scenario("random"))
    for (method, seed), mean in cells.items():  # each cell alone meets the same held-out episodes
        model = MultiHeadDQN.load(root / method / f"seed_{seed}" / "best_policy.zip")
        ev = PopulationEvaluator(sim, model.q_net).evaluate(
            model.parameters_to_vector()[None], 6, torch.Generator().manual_seed(99)
        )
        assert mean == pytest.approx(float(ev.episode_fitness.mean()))
    with open(out / "primary.csv") as f:
        (row,) = list(csv.DictReader(f))
    merl, ea = ([cells[m, s] for s in (0, 1)] for m in ("merl_l1", "ea_only"))
    assert float(row["mean"]) == pytest.approx(np.mean(merl))
    assert float(row["baseline_mean"]) == pytest.approx(np.mean(ea))
    assert "heldout" in (out / "summary.md").read_text()
    # The shifted family: the same cells on evaluate.shifted's scenario, its own tables.
    with open(out / "heldout_shifted_seeds.csv") as f:
        shifted = {(r["method"], int(r["seed"])): float(r["mean"]) for r in csv.DictReader(f)}
    sorted_sim = MOPBSSimulator(make_scenario("random_sorted"))
    model = MultiHeadDQN.load(root / "merl_l1" / "seed_0" / "best_policy.zip")
    ev = PopulationEvaluator(sorted_sim, model.q_net).evaluate(
        model.parameters_to_vector()[None], 6, torch.Generator().manual_seed(99)
    )
    assert shifted["merl_l1", 0] == pytest.approx(float(ev.episode_fitness.mean()))
    assert "random_sorted" in (out / "heldout_shifted.md").read_text()


def test_a_shifted_heldout_test_needs_a_shifted_family():
    with pytest.raises(ConfigError, match="metric='heldout_shifted' needs the shifted family"):
        load_experiment(["experiment=plan_generalize", "primary={metric: heldout_shifted}"])


@pytest.mark.slow
def test_heldout_evaluation_of_methods_with_different_networks(tmp_path):
    methods = ("methods={small: {reward: none, scenario: random}, "
               "linear: {reward: none, scenario: random, dqn.net_arch: [], dqn.heading: true}}")  # fmt: skip
    evaluate = "evaluate={scenario: random, episodes: 5, seed: 99}"
    cfg = tiny_experiment(tmp_path, "seeds=2", methods, evaluate, "baseline=small")
    run_experiment(cfg)
    out = report(tmp_path / "paper")
    with open(out / "heldout.csv") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert {"small", "linear", "random_policy"} <= set(rows)
    assert int(rows["small"]["episodes"]) == int(rows["linear"]["episodes"]) == 10


@pytest.mark.parametrize("name", sorted(p.stem for p in config_dir().joinpath("experiment").glob("*.yaml")))
def test_every_shipped_experiment_builds_valid_cells(name, tmp_path):
    # One seed: a method's cells differ only in it. make_cells composes and validates each.
    cfg = load_experiment([f"experiment={name}", f"runs_dir={tmp_path}", "workers=1", "seeds=[0]"])
    assert [c.method for c in make_cells(cfg)] == list(cfg["methods"])


def test_bad_experiment_configs(tmp_path, capsys):
    assert main(["experiment=paper", "executor=spark"]) == 2
    assert "executor='spark' is invalid" in capsys.readouterr().err
    assert main(["experiment=paper", "baseline=nope"]) == 2
    assert "baseline='nope' is not one of the methods" in capsys.readouterr().err
    assert main(["experiment=paper", "seedz=3"]) == 2
    assert "unknown key 'seedz'" in capsys.readouterr().err
    for bad in ("seeds=0", "seeds=[1,1]", "seeds=[a]", "seeds=[]"):
        assert main(["experiment=paper", bad]) == 2
        assert "is invalid: give a count (seeds=10) or a list of distinct ints" in capsys.readouterr().err
    assert main(["experiment=paper", f"runs_dir={tmp_path}", "methods={a: {reward: l9}}", "baseline=a"]) == 2
    assert "unknown reward 'l9'" in capsys.readouterr().err


def test_seeds_as_a_count_or_a_list_on_the_command_line():
    assert seeds_of(load_experiment(["experiment=paper", "seeds=3"])) == [0, 1, 2]
    assert seeds_of(load_experiment(["experiment=paper", "seeds=[10,12]"])) == [10, 12]
    assert [c.seed for c in make_cells(load_experiment(["experiment=paper", "seeds=[7]"]))] == [7] * 7


@pytest.mark.slow
def test_ray_executor_on_a_two_node_cluster(tmp_path, ray_cluster):
    results = run_experiment(tiny_experiment(tmp_path, "executor=ray"))
    assert sorted(s for *_, s in results) == ["ran"] * 4
    local = tmp_path / "local"
    run_experiment(tiny_experiment(local))
    for method in ("ea_only", "merl_l1"):
        for seed in (0, 1):
            ray_rows = (tmp_path / "paper" / method / f"seed_{seed}" / "metrics.csv").read_text().splitlines()
            local_rows = (local / "paper" / method / f"seed_{seed}" / "metrics.csv").read_text().splitlines()
            # The same numbers wherever a cell ran (the last two columns are wall times).
            assert [r.rsplit(",", 2)[0] for r in ray_rows] == [r.rsplit(",", 2)[0] for r in local_rows]


def _driver(tmp_path, *extra):
    """An experiment driver in a session of its own (so a Ctrl-C can go to its process group)."""
    train = "train={" + ", ".join(f"{k}: {v}" for k, v in TINY.items()) + ", checkpoint_every: 100000}"
    args = ["experiment=paper", "seeds=2", "generations=100000", f"runs_dir={tmp_path}", "workers=2",
            "progress=false", train, METHODS, *extra]  # fmt: skip
    return subprocess.Popen([sys.executable, "-m", "erl_sb3.experiment", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip


@pytest.fixture
def start_driver(tmp_path):
    """Starts :func:`_driver`s; whatever still runs when the test ends, a failed one too, is killed
    with its cells (the driver's whole process group)."""
    started = []

    def start(*extra):
        started.append(_driver(tmp_path, *extra))
        return started[-1]

    yield start
    for driver in started:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
            driver.communicate()


def _wait_for_rows(root, cells, rows, timeout=240):
    deadline = time.time() + timeout
    while time.time() < deadline:
        counts = [
            len(read_metrics(p)) if p.exists() else 0 for p in (root / c / "metrics.csv" for c in cells)
        ]
        if min(counts) >= rows:
            return
        time.sleep(0.2)
    raise AssertionError(f"cells did not reach {rows} rows: {counts}")


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").exists() and "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()


CELLS = ["ea_only/seed_0", "merl_l1/seed_0", "ea_only/seed_1", "merl_l1/seed_1"]  # seed-major


@pytest.mark.parametrize(("how", "status"), [("ctrl-c", 130), ("sigterm", 143)])
@pytest.mark.slow
def test_a_stopped_experiment_checkpoints_every_cell_and_leaves_no_process(
    tmp_path, start_driver, how, status
):
    root = tmp_path / "paper"
    driver = start_driver()
    _wait_for_rows(root, CELLS[:2], 2)  # two cells run at a time: the first two
    pids = [int((root / c / ".lock").read_text()) for c in CELLS[:2]]
    t0 = time.time()
    if how == "ctrl-c":
        os.killpg(driver.pid, signal.SIGINT)  # what a terminal sends to the foreground group
    else:
        driver.send_signal(signal.SIGTERM)  # what kill or a batch scheduler sends the driver
    out, err = driver.communicate(timeout=120)
    assert driver.returncode == status, err
    assert time.time() - t0 < 60
    signum = {"ctrl-c": 2, "sigterm": 15}[how]
    assert err.strip().splitlines()[-1] == (
        f"experiment stopped by signal {signum}: 2 stopped with a checkpoint (a rerun resumes them); rerun to go on"
    )
    assert "Traceback" not in err
    time.sleep(0.5)
    assert not [p for p in pids if _alive(p)]  # no cell outlives the driver
    for c in CELLS[:2]:
        ckpt = torch.load(root / c / "checkpoint.pt", weights_only=True)
        assert ckpt["generation"] == len(read_metrics(root / c / "metrics.csv")) >= 2
    assert not (root / CELLS[2] / "metrics.csv").exists()  # no new cell started after the signal


def test_a_cell_the_driver_stops_is_stopped_with_or_without_a_checkpoint_and_otherwise_failed(tmp_path):
    cell = make_cells(tiny_experiment(tmp_path, "seeds=1"))[0]
    term = -signal.SIGTERM  # a cell that dies of the driver's SIGTERM before its handler is in place
    assert cell_result(cell, term, "ran", told=True) == "stopped_early"
    assert cell_result(cell, STOPPED_EXIT, "ran", told=True) == "stopped_early"
    assert cell_result(cell, term, "ran", told=False) == "failed"  # nobody asked it to stop
    assert cell_result(cell, 1, "ran", told=True) == "failed"
    assert cell_result(cell, 0, "resumed", told=True) == "resumed"
    Path(cell.run_dir).mkdir(parents=True)
    (Path(cell.run_dir) / "checkpoint.pt").write_bytes(b"")
    assert cell_result(cell, term, "ran", told=True) == "stopped"
    said = str(ExperimentStopped(2, [("a", 0, "stopped"), ("a", 1, "stopped_early"), ("b", 0, "ran")]))
    assert said == (
        "experiment stopped by signal 2: 1 stopped with a checkpoint (a rerun resumes them), "
        "1 stopped before their first checkpoint (a rerun starts them over); rerun to go on"
    )


@pytest.mark.slow
def test_cells_die_with_a_killed_driver(tmp_path, start_driver):
    root = tmp_path / "paper"
    driver = start_driver()
    _wait_for_rows(root, CELLS[:2], 2)
    pids = [int((root / c / ".lock").read_text()) for c in CELLS[:2]]
    driver.kill()
    driver.communicate(timeout=60)
    deadline = time.time() + 60
    while time.time() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.2)
    assert not [p for p in pids if _alive(p)]
    for c in CELLS[:2]:  # they were told (SIGTERM) and checkpointed on the way out
        assert torch.load(root / c / "checkpoint.pt", weights_only=True)["generation"] >= 2


def test_a_failing_cell_fails_alone(tmp_path, monkeypatch, capsys):
    (tmp_path / "broken_reward.py").write_text(BROKEN_REWARD)
    monkeypatch.syspath_prepend(str(tmp_path))  # spawned cells get the driver's sys.path
    methods = "methods={ea_only: {reward: none}, broken: {reward: 'broken_reward:Broken'}}"
    assert main(["experiment=paper", "seeds=1", "generations=2", f"runs_dir={tmp_path}", "workers=2",
                 "progress=false", "train={" + ", ".join(f"{k}: {v}" for k, v in TINY.items()) + "}",
                 methods]) == 1  # fmt: skip
    captured = capsys.readouterr()
    assert "failed cells (rerun to retry them): ['broken/seed_0']" in captured.err
    assert "'failed': 1" in captured.out and "'ran': 1" in captured.out
    assert (tmp_path / "paper" / "ea_only" / "seed_0" / "best_policy.zip").exists()


BROKEN_REWARD = """
from erl_sb3.rewards import RewardFunction


class Broken(RewardFunction):
    name = "broken"

    def compute(self, sim, prev, actions, state):
        raise RuntimeError("this plugin is broken")
"""


def test_a_second_driver_of_one_experiment_is_refused(tmp_path):
    from erl_sb3.utils.io import run_lock

    with run_lock(tmp_path / "paper"):
        child = subprocess.run([sys.executable, "-c", "import sys; from erl_sb3.experiment import main; "
                                f"sys.exit(main(['experiment=paper', 'runs_dir={tmp_path}', 'seeds=1']))"],
                               capture_output=True, text=True)  # fmt: skip
    assert child.returncode != 0 and "is being written by another process" in child.stderr


@pytest.mark.slow
def test_a_rerun_with_changed_settings_is_refused_unless_retrain(tmp_path, capsys):
    run_experiment(tiny_experiment(tmp_path, "seeds=1"))
    changed = "methods={ea_only: {reward: none, ea.mutation_strength: 0.3}, merl_l1: {reward: l1}}"
    args = ["experiment=paper", "seeds=1", "generations=2", f"runs_dir={tmp_path}", "workers=2", "progress=false",
            "train={" + ", ".join(f"{k}: {v}" for k, v in TINY.items()) + "}", changed]  # fmt: skip
    before = (tmp_path / "paper" / "experiment.yaml").read_bytes()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert (
        "1 cells of 'paper' ran with other settings: ea_only/seed_0: ea.mutation_strength 0.5 -> 0.3" in err
    )
    assert "retrain=true" in err
    assert (tmp_path / "paper" / "experiment.yaml").read_bytes() == before  # nothing written
    results = run_experiment(load_experiment([*args, "retrain=true"]))
    assert sorted(results) == [("ea_only", 0, "ran"), ("merl_l1", 0, "skipped")]
    assert main(args) == 0  # now every cell matches its settings


def test_report_leaves_unfinished_cells_out_unless_asked(tmp_path, capsys):
    run_experiment(tiny_experiment(tmp_path, "seeds=2", "methods={ea_only: {reward: none}}"))
    root = tmp_path / "paper"
    short = root / "ea_only" / "seed_1" / "metrics.csv"
    rows = short.read_text().splitlines()
    short.write_text("\n".join(rows[:2]) + "\n")  # cut to 1 of 2 generations
    report(root)
    text = (root / "report" / "summary.md").read_text()
    assert "**1 unfinished cells left out (include_unfinished=true counts them):** ea_only/seed_1" in text
    with open(root / "report" / "final_scores.csv") as f:
        assert [r["runs"] for r in csv.DictReader(f)] == ["1"]
    from erl_sb3.report import main as report_main

    assert report_main([str(root), "include_unfinished=true"]) == 0
    assert "unfinished cells included, as they stand" in capsys.readouterr().out
    with open(root / "report" / "final_scores.csv") as f:
        assert [r["runs"] for r in csv.DictReader(f)] == ["2"]


def test_workers_times_threads_above_the_cores_is_refused(tmp_path, capsys):
    import os

    cores = os.cpu_count() or 1
    args = ["experiment=paper", "seeds=2", "generations=1", f"runs_dir={tmp_path}", f"workers={cores}"]
    assert main([*args, "+train.threads=2", "progress=false"]) == 2
    err = capsys.readouterr().err
    assert f"workers={cores} x threads=2 = {2 * cores} exceeds this machine's {cores} cores" in err
    assert not list(tmp_path.iterdir())
