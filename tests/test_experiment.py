"""Experiment runner and report: statistics against direct computations, skipping, resuming, Ray."""

import csv
import math

import numpy as np
import pytest
from scipy import stats

from erl_sb3.experiment import load_experiment, main, make_cells, run_experiment, seeds_of
from erl_sb3.report import final_table, load_curves, report
from erl_sb3.utils.runs import METRICS

TINY = {"ea.population_size": 4, "ea.elites": 1, "dqn.gradient_steps": 5, "dqn.buffer_size": 10000, "dqn.batch_size": 32,
        "dqn.net_arch": [8], "scenario.horizon": 20}  # fmt: skip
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
    rows = {r["method"]: r for r in final_table(curves, "ea_only")}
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
        "final_scores.md",
        "trajectory_ea_only.png",
        "trajectory_merl_l1.png",
    ):
        assert (out / name).exists(), name


def test_heldout_evaluation_beside_a_random_policy(tmp_path):
    cfg = tiny_experiment(tmp_path, "seeds=1", "methods={ea_only: {reward: none, scenario: random}}",
                          "evaluate={scenario: random, episodes: 20, seed: 99}")  # fmt: skip
    run_experiment(cfg)
    out = report(tmp_path / "paper")
    with open(out / "heldout.csv") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"ea_only", "random_policy"}
    assert int(rows["ea_only"]["episodes"]) == 20
    assert float(rows["random_policy"]["minus_random"]) == 0.0
    assert (out / "heldout.png").exists()


def test_heldout_evaluation_of_methods_with_different_networks(tmp_path):
    methods = ("methods={small: {reward: none, scenario: random}, "
               "linear: {reward: none, scenario: random, dqn.net_arch: [], dqn.heading: true}}")  # fmt: skip
    evaluate = "evaluate={scenario: random, episodes: 5, seed: 99}"
    cfg = tiny_experiment(tmp_path, "seeds=2", methods, evaluate, "baseline=small")
    run_experiment(cfg)
    out = report(tmp_path / "paper")
    with open(out / "heldout.csv") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"small", "linear", "random_policy"}
    assert int(rows["small"]["episodes"]) == int(rows["linear"]["episodes"]) == 10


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


def test_ray_executor_on_a_local_instance(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        results = run_experiment(tiny_experiment(tmp_path, "executor=ray"))
    finally:
        ray.shutdown()
    assert sorted(s for *_, s in results) == ["ran"] * 4
    local = tmp_path / "local"
    run_experiment(tiny_experiment(local))
    for method in ("ea_only", "merl_l1"):
        for seed in (0, 1):
            ray_rows = (tmp_path / "paper" / method / f"seed_{seed}" / "metrics.csv").read_text().splitlines()
            local_rows = (local / "paper" / method / f"seed_{seed}" / "metrics.csv").read_text().splitlines()
            # The same numbers wherever a cell ran (the last two columns are wall times).
            assert [r.rsplit(",", 2)[0] for r in ray_rows] == [r.rsplit(",", 2)[0] for r in local_rows]
