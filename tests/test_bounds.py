"""The per-episode limit (``python -m erl_sb3.bounds``): the analytic upper bound, the held-out
episodes an evaluation meets, and the clairvoyant search's rows, resumed and skipped as train runs."""

import csv

import pytest
import torch

from erl_sb3.bounds import held_out_tasks, main, upper_bound
from erl_sb3.domains import make_domain
from erl_sb3.domains.mopbs import MOPBSSimulator, make_scenario


def test_the_upper_bound_counts_the_robots_and_the_tasks_a_linked_chain_reaches_in_time():
    s = make_scenario("paper", n_agents=2, horizon=40)  # comm 20000, speed 1000, task radius 1000
    tasks = torch.tensor(
        [[[30000.0, 0.0], [0.0, 41000.0], [0.0, 44000.0], [-50000.0, 0.0]]], dtype=torch.float64
    )
    # 29000 away: 2 robots, 29 steps; 40000: 2 robots, 40 steps; 43000: 3 robots (only 2); 49000: 3 and 49 steps.
    assert upper_bound(s, tasks).tolist() == [2 + 2]


def test_the_held_out_episodes_are_those_an_evaluation_with_the_seed_meets():
    s = make_scenario("swarm16_random")
    tasks = held_out_tasks(s, 3, 1000003)
    drawn = make_domain(s).draw(3, torch.Generator().manual_seed(1000003))
    assert torch.equal(tasks, drawn.tasks.double())
    # ... and those the scripted plans meet with the same seed (the chains' column of bounds.csv).
    assert torch.equal(tasks, MOPBSSimulator(s).reset(3, seed=1000003).tasks.double())
    with pytest.raises(ValueError, match="draws its tasks"):
        held_out_tasks(make_scenario("swarm16"), 1, 0)


def test_the_command_writes_a_row_an_episode_and_skips_finished_searches(tmp_path, capsys):
    argv = ["scenario=swarm16_random", "episodes=2", "seconds=2", f"out={tmp_path}", "search=[learner=plan,reward=none,ea.population_size=8,ea.elites=1,threads=1,progress=false,log_interval=0]"]  # fmt: skip
    assert main(argv) == 0
    with open(tmp_path / "bounds.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["episode"] for r in rows] == ["0", "1"]
    for r in rows:
        assert float(r["clairvoyant"]) == max(float(r["search"]), float(r["chain"]))
        assert float(r["chain"]) <= float(r["upper_bound"]) and float(r["search"]) <= float(r["upper_bound"])
    metrics = tmp_path / "search" / "episode_0" / "metrics.csv"
    before = metrics.read_bytes()
    assert main(argv) == 0  # finished searches are read, not run again
    assert metrics.read_bytes() == before
    assert main([*argv[:2], "seconds=4", *argv[3:]]) == 0  # a larger budget resumes them
    with open(tmp_path / "bounds.csv") as f:
        assert all(
            float(r["search_seconds"]) >= 4 or float(r["search"]) == float(r["upper_bound"])
            for r in csv.DictReader(f)
        )
    assert main(["scenario=swarm16", f"out={tmp_path}"]) == 2
    assert "draws its tasks" in capsys.readouterr().err
