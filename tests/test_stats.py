"""The comparison statistics against SciPy or hand-computed cases; the env-step budget rule; the
pre-registered test's parsing and its place at the top of the report."""

import csv
import math
import re

import numpy as np
import pytest
from scipy import stats

from erl_sb3.config import ConfigError
from erl_sb3.experiment import check_primary, load_experiment
from erl_sb3.merl.callbacks import METRICS
from erl_sb3.report import (
    compare,
    load_runs,
    reach_table,
    reference_table,
    report,
    run_metric,
    step_grid_curves,
    summary,
)
from erl_sb3.stats import (
    holm,
    mannwhitney_p,
    mean_difference_ci,
    probability_of_improvement,
    probability_of_improvement_ci,
)
from erl_sb3.utils.io import fitness_at_seconds, fitness_at_steps, read_metrics, steps_to_reach

X = np.array([4.0, 6.0, 5.0, 5.0, 7.0, 6.0])
Y = np.array([3.0, 4.0, 4.0, 2.0, 5.0, 5.0])


def test_mann_whitney_is_scipys_with_ties():
    for alternative in ("greater", "less", "two-sided"):
        assert mannwhitney_p(X, Y, alternative) == stats.mannwhitneyu(X, Y, alternative=alternative).pvalue
    assert math.isnan(mannwhitney_p(np.ones(3), np.ones(4)))  # every score equal: no test


def test_probability_of_improvement_by_hand_and_as_u_over_nm():
    # x = [1, 2], y = [1, 3]: pairs (1,1) tie, (1,3) loss, (2,1) win, (2,3) loss -> (0.5 + 1) / 4
    assert probability_of_improvement(np.array([1.0, 2.0]), np.array([1.0, 3.0])) == 0.375
    u = stats.mannwhitneyu(X, Y).statistic
    assert probability_of_improvement(X, Y) == pytest.approx(u / (len(X) * len(Y)))
    lo, hi = probability_of_improvement_ci(X, Y)
    assert 0 <= lo <= probability_of_improvement(X, Y) <= hi <= 1
    assert probability_of_improvement_ci(X, Y) == (lo, hi)  # seeded
    assert probability_of_improvement_ci(np.full(4, 8.0), np.full(5, 6.0)) == (1.0, 1.0)


def test_mean_difference_ci_is_welchs_interval():
    diff, lo, hi = mean_difference_ci(X, Y)
    assert diff == pytest.approx(X.mean() - Y.mean())
    va, vb = X.var(ddof=1) / len(X), Y.var(ddof=1) / len(Y)
    df = (va + vb) ** 2 / (va**2 / (len(X) - 1) + vb**2 / (len(Y) - 1))
    half = stats.t.ppf(0.975, df) * math.sqrt(va + vb)
    assert (lo, hi) == pytest.approx((diff - half, diff + half))


def test_holm_by_hand():
    # sorted 0.01, 0.03, 0.04 (m = 3): 3 * 0.01 = 0.03, max(0.03, 2 * 0.03) = 0.06, max(0.06, 0.04) = 0.06
    assert holm([0.04, 0.01, 0.03]) == pytest.approx([0.06, 0.03, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    adjusted = holm([0.02, float("nan"), 0.01])
    assert (
        adjusted[0] == pytest.approx(0.02) and math.isnan(adjusted[1]) and adjusted[2] == pytest.approx(0.02)
    )


def rows(env_steps, best):
    return [{"env_steps": str(s), "best_fitness": str(b)} for s, b in zip(env_steps, best, strict=True)]


def test_g_at_steps_is_the_best_so_far_within_the_budget():
    r = rows([100, 250, 400], [2.0, 4.0, 3.0])
    assert math.isnan(fitness_at_steps(r, 99))  # nothing finished within 99 steps
    assert [fitness_at_steps(r, s) for s in (100, 249, 250, 399, 400, 10_000)] == [
        2.0,
        2.0,
        4.0,
        4.0,
        4.0,
        4.0,
    ]
    grid = step_grid_curves({0: r, 1: rows([50, 300], [1.0, 5.0])}, np.array([100.0, 300.0, 500.0]))
    assert grid.tolist() == [[2.0, 4.0, 4.0], [1.0, 5.0, 5.0]]


def test_g_at_seconds_counts_wall_time_as_g_at_steps_counts_env_steps():
    r = [{"wall_time": str(t), "env_steps": "1", "best_fitness": str(b)} for t, b in ((0.5, 2.0), (1.5, 4.0))]
    assert math.isnan(fitness_at_seconds(r, 0.4)) and [fitness_at_seconds(r, s) for s in (0.5, 1.4, 300)] == [
        2.0,
        2.0,
        4.0,
    ]
    primary = check_primary(
        load_experiment(["experiment=budget", "primary={metric: fitness_at_seconds, seconds: 300}"])
    )
    assert primary["seconds"] == 300 and primary["steps"] is None


def test_seconds_to_g_is_the_wall_time_a_run_first_reached_the_goal():
    r = [{"wall_time": str(t), "env_steps": "1", "best_fitness": str(b)} for t, b in ((0.5, 2.0), (1.5, 8.0))]
    assert [run_metric(r, "seconds_to_fitness", g) for g in (2, 5, 8)] == [0.5, 1.5, 1.5]
    assert run_metric(r, "seconds_to_fitness", 9) == math.inf  # never reached
    primary = check_primary(load_experiment(["experiment=plan_default"]))
    assert (primary["metric"], primary["fitness"], primary["alternative"]) == (
        "seconds_to_fitness",
        8,
        "less",
    )
    # Lower is better: the probability of improvement counts the faster runs, and never-reached
    # runs tie one another.
    faster, slower = np.array([1.0, 2.0, math.inf]), np.array([3.0, math.inf, math.inf])
    row = compare(faster, slower, "mannwhitney", "less")
    assert row["p_improvement"] == pytest.approx(7 / 9)  # 1 and 2 beat all three; inf ties two infs
    assert row["median"] == 2.0 and row["baseline_median"] == math.inf
    assert row["p"] == pytest.approx(stats.mannwhitneyu(faster, slower, alternative="less").pvalue)
    never = [{"wall_time": "9", "env_steps": "90", "best_fitness": "3"}]
    (table,) = reach_table({"m": {0: r, 1: r, 2: never}}, 8)
    assert table == {
        "method": "m",
        "runs": 3,
        "runs_reaching": 2,
        "median_seconds": 1.5,
        "median_env_steps": 1.0,
    }


def test_primary_parsing_fills_defaults_and_refuses_bad_values():
    cfg = load_experiment(["experiment=budget"])
    primary = check_primary(cfg)
    assert (
        primary["metric"] == "fitness_at_steps"
        and primary["steps"] == 500000
        and primary["test"] == "mannwhitney"
    )
    short = load_experiment(["experiment=budget", "primary={metric: final}"])
    assert check_primary(short)["methods"] == [m for m in short["methods"] if m != "ea_only"]
    assert check_primary(load_experiment(["experiment=paper"])) is None
    for bad, message in [
        ("primary={metric: auc}", "primary.metric='auc' is invalid"),
        ("primary={metric: fitness_at_steps}", "primary.steps=None is invalid"),
        ("primary={metric: final, steps: 100}", "primary.steps=100 is invalid"),
        ("primary={metric: fitness_at_seconds}", "primary.seconds=None is invalid"),
        ("primary={metric: final, seconds: 300}", "primary.seconds=300 is invalid"),
        ("primary={metric: final, methods: [ea_only]}", "primary.methods=['ea_only'] is invalid"),
        ("primary={metric: final, alpha: 1.5}", "primary.alpha=1.5 is invalid"),
        ("primary={metric: final, test: ttest}", "primary.test='ttest' is invalid"),
        ("primary={metric: final, tails: 1}", "unknown key 'tails' in primary"),
        ("primary={metric: heldout}", "primary.metric='heldout' needs the held-out episodes"),
    ]:
        with pytest.raises((ConfigError, KeyError), match=re.escape(message)):
            load_experiment(["experiment=budget", bad])


def write_cell(root, method, seed, env_steps, best, fates):
    d = root / method / f"seed_{seed}"
    d.mkdir(parents=True)
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=METRICS)
        w.writeheader()
        for g, (s, b, fate) in enumerate(zip(env_steps, best, fates, strict=True)):
            w.writerow(
                {k: 0 for k in METRICS}
                | {"generation": g, "env_steps": s, "best_fitness": b, "rl_fate": fate}
            )


@pytest.mark.filterwarnings("error::RuntimeWarning")  # SciPy's precision warnings stay inside the report
def test_report_states_the_pre_registered_test_first(tmp_path):
    ea, merl = [3.0, 4.0, 4.0, 2.0, 5.0, 4.0], [5.0, 6.0, 5.0, 5.0, 7.0, 6.0]
    for seed, (a, b) in enumerate(zip(ea, merl, strict=True)):
        write_cell(tmp_path, "ea_only", seed, [1000, 2000], [1.0, a], ["", ""])
        # MERL reaches its final G only at 3000 env steps: within 2000 it has 2.
        write_cell(tmp_path, "merl", seed, [1000, 3000], [2.0, b], ["", "elite" if seed % 2 else "discarded"])
    (tmp_path / "experiment.yaml").write_text(
        "name: fixture\nbaseline: ea_only\nmethods: {ea_only: {}, merl: {}}\n"
        "primary: {metric: fitness_at_steps, steps: 2000, test: mannwhitney, alternative: greater, alpha: 0.05}\n"
    )
    out = report(tmp_path)
    text = (out / "summary.md").read_text()
    assert text.index("## Pre-registered test") < text.index(
        "## Exploratory comparisons (not pre-registered)"
    )
    with open(out / "primary.csv") as f:
        (row,) = list(csv.DictReader(f))
    # Within 2000 steps MERL has G = 2 on every seed, below EA-only: not significant, as declared.
    assert float(row["mean"]) == 2.0 and row["significant"] == "False"
    assert float(row["p"]) == pytest.approx(stats.mannwhitneyu([2.0] * 6, ea, alternative="greater").pvalue)
    with open(out / "comparisons.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert float(row["p"]) == pytest.approx(stats.mannwhitneyu(merl, ea).pvalue)
    assert float(row["p_improvement"]) == pytest.approx(
        probability_of_improvement(np.array(merl), np.array(ea))
    )
    with open(out / "migrant_fates.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert (row["judged"], row["elite"], row["selected"], row["discarded"]) == ("6", "3", "0", "3")
    with open(out / "budgets.csv") as f:
        budgets = {(r["env_steps"], r["method"]): r for r in csv.DictReader(f)}
    assert float(budgets[("2e+03", "merl")]["mean"]) == 2.0  # the largest budget every run reaches
    assert budgets[("2e+03", "merl")]["runs_reaching"] == "6"
    assert (out / "env_step_curves.png").read_bytes()[:4] == b"\x89PNG"
    # MERL reaches EA-only's final G at 3000 env steps (1.5x EA-only's 2000), or at 1000 on seed 3,
    # where EA-only ends at 2 (0.5x).
    with open(out / "steps_to_baseline.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert (row["method"], row["pairs"], row["within_half"], row["never"]) == ("merl", "6", "1", "0")
    assert float(row["median_share"]) == 1.5
    rows = read_metrics(tmp_path / "merl" / "seed_0" / "metrics.csv")
    assert steps_to_reach(rows, 2.0) == 1000.0 and steps_to_reach(rows, 99.0) == float("inf")


def test_a_heldout_primary_test_runs_on_the_held_out_means_not_on_training(tmp_path):
    for seed in range(4):  # in training MERL is ahead on every seed
        write_cell(tmp_path, "ea_only", seed, [1000, 2000], [1.0, 3.0], ["", ""])
        write_cell(tmp_path, "merl", seed, [1000, 2000], [1.0, 7.0], ["", ""])
    cfg = {"name": "fixture", "baseline": "ea_only", "methods": {"ea_only": {}, "merl": {}},
           "evaluate": {"scenario": "random", "episodes": 5, "seed": 1},
           "primary": {"metric": "heldout", "test": "mannwhitney", "alternative": "greater"}}  # fmt: skip
    held = {"ea_only": np.array([5.0, 6.0, 5.5, 6.5]), "merl": np.array([4.0, 6.2, 5.0, 4.5])}
    out = tmp_path / "report"
    out.mkdir()
    text = summary(load_runs(tmp_path), cfg, out, {"heldout": held})
    with open(out / "primary.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert float(row["mean"]) == pytest.approx(held["merl"].mean())
    assert float(row["p"]) == pytest.approx(
        stats.mannwhitneyu(held["merl"], held["ea_only"], alternative="greater").pvalue
    )
    assert row["significant"] == "False" and "heldout" in text
    assert not (out / "heldout_comparisons.csv").exists()  # the test itself is the held-out comparison
    # Without a held-out primary test, the same means are compared as exploratory (two-sided).
    summary(load_runs(tmp_path), {**cfg, "primary": None}, out, {"heldout": held})
    with open(out / "heldout_comparisons.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert float(row["p"]) == pytest.approx(stats.mannwhitneyu(held["merl"], held["ea_only"]).pvalue)


def test_a_shifted_heldout_test_reads_the_shifted_familys_means(tmp_path):
    for seed in range(4):
        write_cell(tmp_path, "ea_only", seed, [1000, 2000], [1.0, 3.0], ["", ""])
        write_cell(tmp_path, "merl", seed, [1000, 2000], [1.0, 7.0], ["", ""])
    cfg = {"name": "fixture", "baseline": "ea_only", "methods": {"ea_only": {}, "merl": {}},
           "evaluate": {"scenario": "random", "episodes": 5, "seed": 1, "shifted": "random_sorted"},
           "primary": {"metric": "heldout"}, "secondary": [{"metric": "heldout_shifted", "alternative": "two-sided"}]}  # fmt: skip
    held = {"ea_only": np.array([5.0, 6.0, 5.5, 6.5]), "merl": np.array([4.0, 6.2, 5.0, 4.5])}
    shifted = {"ea_only": np.array([2.0, 2.5, 3.0, 2.0]), "merl": np.array([4.0, 4.2, 5.0, 4.5])}
    out = tmp_path / "report"
    out.mkdir()
    summary(load_runs(tmp_path), cfg, out, {"heldout": held, "heldout_shifted": shifted})
    with open(out / "secondary_1.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert float(row["mean"]) == pytest.approx(shifted["merl"].mean())
    assert float(row["p"]) == pytest.approx(stats.mannwhitneyu(shifted["merl"], shifted["ea_only"]).pvalue)


def test_the_eval_metrics_read_the_last_evaluation_within_the_budget_not_the_best():
    r = [{"wall_time": str(t), "env_steps": str(s), "best_fitness": str(b), "eval_score": str(e)}
         for t, s, b, e in ((10, 100, 1.0, 0.5), (20, 200, 2.0, 0.9), (30, 300, 2.0, 0.2))]  # fmt: skip
    assert run_metric(r, "eval_final") == 0.2  # the policy at the end, though 0.9 was evaluated before
    assert [run_metric(r, "eval_at_seconds", s) for s in (15, 25, 300)] == [0.5, 0.9, 0.2]
    assert run_metric(r, "eval_at_steps", 250) == 0.9
    assert math.isnan(run_metric(r, "eval_at_seconds", 5))  # its first evaluation came later


def write_eval_cell(root, method, seed, env_steps, evals):
    d = root / method / f"seed_{seed}"
    d.mkdir(parents=True)
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(
            f, fieldnames=["generation", "best_fitness", "env_steps", "wall_time", "eval_score"]
        )
        w.writeheader()
        for g, (s, e) in enumerate(zip(env_steps, evals, strict=True)):
            w.writerow(
                {
                    "generation": g,
                    "best_fitness": e,
                    "env_steps": s,
                    "wall_time": 100 * (g + 1),
                    "eval_score": e,
                }
            )


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_secondary_tests_have_their_own_baseline_and_equal_frames_is_the_baselines_median(tmp_path):
    for seed in range(5):
        write_eval_cell(tmp_path, "peer", seed, [1000, 2000 + seed], [0.1, 0.5])  # median final frames 2002
        write_eval_cell(tmp_path, "best", seed, [1000, 2002, 50000], [0.0, 0.3, 0.9])
        write_eval_cell(tmp_path, "ea_only", seed, [20000, 40000, 60000], [0.0, 0.1, 0.2])
    (tmp_path / "experiment.yaml").write_text(
        "name: fixture\nbaseline: peer\nmethods: {ea_only: {}, best: {}, peer: {}}\n"
        "primary: {metric: eval_at_seconds, seconds: 300, methods: [best]}\n"
        "secondary:\n  - {metric: eval_at_seconds, seconds: 300, baseline: ea_only, methods: [best]}\n"
        "  - {metric: eval_at_steps, steps: final, methods: [best]}\n"
    )
    out = report(tmp_path)
    text = (out / "summary.md").read_text()
    assert "at 2e+03 env steps" in text  # steps: final is the peer's median final frames
    read = {name: read_metrics(out / f"{name}.csv") for name in ("primary", "secondary_1", "secondary_2")}
    assert [float(read[n][0]["mean"]) for n in read] == [0.9, 0.9, 0.3]
    assert float(read["secondary_1"][0]["baseline_mean"]) == 0.2  # ea_only, its own baseline
    assert float(read["secondary_2"][0]["baseline_mean"]) == 0.5
    assert read["primary"][0]["significant"] == "True"
    assert (out / "eval_wall_time_curves.png").read_bytes()[:4] == b"\x89PNG"
    comparisons = read_metrics(out / "comparisons.csv")
    assert {r["method"]: float(r["mean"]) for r in comparisons} == {
        "ea_only": 0.2,
        "best": 0.9,
    }  # eval, not best G


def test_a_secondary_test_is_checked_as_the_primary_is():
    for bad, message in [
        ("+secondary=[{metric: eval_at_steps, baseline: nobody}]", "secondary[0].baseline='nobody'"),
        ("+secondary=[{metric: eval_at_steps}]", "secondary[0].steps=None is invalid"),
        ("+secondary=[{metric: final, steps: final}]", "secondary[0].steps='final' is invalid"),
        ("+secondary={metric: final}", "give a list of tests"),
    ]:
        with pytest.raises(ConfigError, match=re.escape(message)):
            load_experiment(["experiment=budget", bad])


def test_the_references_table_names_the_domains_team_score_and_shares_only_a_positive_best():
    rows = reference_table({}, {"random": -0.7, "hold": 0.0}, {"best": np.array([1.0, 2.0])}, score="return")
    assert [list(r) for r in rows] == [["policy", "mean_return", "share_of_best_scripted"]] * 3
    assert rows[-1]["mean_return"] == 1.5 and math.isnan(rows[-1]["share_of_best_scripted"])
