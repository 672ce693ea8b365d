"""BenchMARL's learners as peers on VMAS: one small collection batch each, the run directory the
report reads, the evaluated return as BenchMARL logs it, resume, the wall-time budget, the
experiment runner's cells and bad input."""

import csv
from pathlib import Path

import pytest
import yaml

from erl_sb3.config import ConfigError
from erl_sb3.experiment import Cell, cell_status, load_experiment, make_cells, plan_cell
from erl_sb3.train import main, parse_cli, train, validate

pytest.importorskip("vmas")
pytest.importorskip("benchmarl")

SMALL = ["domain=vmas", "scenario=navigation", "peer.frames_per_batch=400", "eval_episodes=4", "threads=1",
         "progress=false", "checkpoint_every=1"]  # fmt: skip


def rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def benchmarl_eval_returns(run_dir: Path) -> list[float]:
    """What BenchMARL's own csv logger wrote for ``eval/reward/episode_reward_mean``."""
    (path,) = (run_dir / "benchmarl").glob("*/*/scalars/eval_reward_episode_reward_mean.csv")
    return [float(line.split(",")[1]) for line in path.read_text().splitlines() if line]


@pytest.mark.parametrize("algorithm", ["mappo", "qmix", "iql"])
def test_a_peer_writes_the_rows_the_report_reads_with_benchmarls_own_eval_return(tmp_path, algorithm):
    main([*SMALL, f"algorithm={algorithm}", "generations=1", f"runs_dir={tmp_path}", "name=run"])
    run_dir = tmp_path / "run"
    (row,) = rows(run_dir)
    assert int(row["env_steps"]) == 400  # BenchMARL's frames: 10 environments x 40 steps
    assert float(row["wall_time"]) == pytest.approx(float(row["generation_seconds"]), abs=1.0)
    assert float(row["eval_seconds"]) > 0
    assert float(row["eval_score"]) == pytest.approx(benchmarl_eval_returns(run_dir)[-1], rel=1e-5)
    record = yaml.safe_load((run_dir / "peer.yaml").read_text())
    assert record["algorithm"] == algorithm and record["task_changes"] == {}
    assert {"benchmarl", "torchrl", "vmas", "torch"} <= set(record["versions"])
    changes = record["experiment_changes"]
    assert changes["prefer_continuous_actions"] is False and changes["loggers"] == ["csv"]
    assert changes["render"] is False and changes["evaluation_episodes"] == 4
    assert changes["sampling_device"] == changes["train_device"] == "cpu"


def test_a_peer_resumes_from_its_benchmarl_checkpoint(tmp_path):
    main([*SMALL, "algorithm=mappo", "generations=1", f"runs_dir={tmp_path}", "name=run"])
    run_dir = tmp_path / "run"
    first = rows(run_dir)
    main([f"resume={run_dir}", "generations=2"])
    after = rows(run_dir)
    assert after[0] == first[0]  # the rows before the checkpoint are kept as they were
    assert [int(r["generation"]) for r in after] == [0, 1]
    assert [int(r["env_steps"]) for r in after] == [400, 800]  # the frame counter goes on
    assert float(after[1]["wall_time"]) > float(after[0]["wall_time"])
    assert len(benchmarl_eval_returns(run_dir)) >= 2  # BenchMARL's own folder goes on too


def test_max_seconds_ends_a_peer_with_an_evaluation_and_a_checkpoint(tmp_path, capsys):
    main([*SMALL, "algorithm=mappo", "max_seconds=0.01", f"runs_dir={tmp_path}", "name=run"])
    run_dir = tmp_path / "run"
    assert len(rows(run_dir)) == 1  # the first iteration already spent the budget
    cell = Cell("mappo", 0, (), str(run_dir), generations=100, max_seconds=0.01)
    assert cell_status(cell) == "done" and plan_cell(cell) == "skipped"
    main([f"resume={run_dir}", "max_seconds=0.01"])
    assert "nothing to do" in capsys.readouterr().err
    assert plan_cell(Cell("mappo", 0, (), str(run_dir), generations=100, max_seconds=1e6)) == "resumed"


def test_the_declared_experiments_run_peers_beside_merl_seed_by_seed(tmp_path):
    for name in ("vmas_navigation", "vmas_balance"):
        cells = make_cells(load_experiment([f"experiment={name}", f"runs_dir={tmp_path}"]))  # each validated
        assert [c.method for c in cells[:6]] == ["ea_only", "best", "rl_only", "mappo", "qmix", "iql"]
        assert {c.seed for c in cells[:6]} == {0} and {c.max_seconds for c in cells} == {300}


@pytest.mark.parametrize(
    ("override", "says"),
    [
        (["domain=mopbs", "scenario=paper_flags"], "give domain=vmas"),
        (["peer.eval_every=0"], "peer.eval_every"),
        (["peer.frames=10"], "peer.frames"),
        (["eval_episodes=0"], "eval_episodes"),
        (["scenario=dispersion", "+scenario.extra=1"], "extra"),
    ],
)
def test_bad_peer_settings_are_refused_by_name(override, says):
    with pytest.raises((ConfigError, KeyError, ValueError), match=says):
        validate(parse_cli(["domain=vmas", "algorithm=mappo", *override]))


def test_a_vmas_scenario_benchmarl_has_no_task_for_is_refused():
    with pytest.raises(ConfigError, match="BenchMARL's VMAS tasks"):
        validate(parse_cli(["domain=vmas", "algorithm=mappo", "scenario=simple"]))


def test_train_returns_the_run_directory(tmp_path):
    cfg = parse_cli([*SMALL, "algorithm=iql", "generations=1", f"runs_dir={tmp_path}", "name=run"])
    assert train(cfg) == tmp_path / "run"
