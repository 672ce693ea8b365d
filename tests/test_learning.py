"""Regression test for learning quality: what the tuned defaults won must not be lost."""

import csv

from erl_sb3.domains.mopbs import MOPBSSimulator, make_scenario
from erl_sb3.domains.mopbs.scripted import RandomPolicy, run_policy
from erl_sb3.train import parse_cli, train


def test_short_merl_run_completes_tasks_that_a_random_policy_never_does(tmp_path):
    """40 generations of the default MERL (L2 reward, seed 0) on the paper scenario complete at
    least one task with every agent connected (G >= 5); 500 random episodes never complete one
    (G <= 4). The run is deterministic on CPU, so the margin does not depend on the machine's speed."""
    sim = MOPBSSimulator(make_scenario("paper"))
    final, _ = run_policy(sim, RandomPolicy(sim, seed=0), 500)
    assert int(final.done_tasks.sum()) == 0 and float(sim.global_reward(final).max()) <= 4.0

    args = ["reward=l2", "seed=0", "generations=40", "dqn.buffer_size=200000", "checkpoint_every=100",
            "progress=false", f"runs_dir={tmp_path}", "name=short"]  # fmt: skip
    run_dir = train(parse_cli(args))
    with open(run_dir / "metrics.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    assert float(last["best_fitness"]) >= 5.0
    assert float(last["champion_tasks"]) >= 1.0 and float(last["champion_alive"]) == 4.0
