"""Every bad input and every stop ends in one clear line, and nothing saved is lost: plugins that
return NaN or raise, a full disk mid-checkpoint, a deleted run directory, a resume with nothing to
do, and the small things a new user meets (the run directory named first, a log table at the end,
short did-you-mean errors, plain --help, one thread rule for Python and the command line)."""

import errno
import shutil

import pytest
import torch

from erl_sb3 import MERL, MOPBSEnv, MultiHeadDQN
from erl_sb3.config import compose
from erl_sb3.train import main, run_directory
from erl_sb3.utils.io import read_metrics

TINY = [
    "scenario=paper", "scenario.horizon=20", "ea.population_size=4", "ea.elites=1", "dqn.net_arch=[8]", "ea.init=default",
    "dqn.buffer_size=2000", "dqn.gradient_steps=2", "dqn.batch_size=16", "progress=false", "reward=l1",
]  # fmt: skip

PLUGINS = """
import torch
from erl_sb3.rewards import RewardFunction


class NanReward(RewardFunction):
    name = "nan_reward"

    def compute(self, sim, prev, actions, state):
        return torch.full(state.alive.shape, float("nan"))


class WrongShape(RewardFunction):
    def compute(self, sim, prev, actions, state):
        return torch.zeros(state.alive.shape[0], 1)


class Raises(RewardFunction):
    def compute(self, sim, prev, actions, state):
        raise ZeroDivisionError("the plugin's own bug")
"""


def one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def rows(run_dir):
    return [{k: v for k, v in r.items() if k not in ("generation_seconds", "wall_time")}
            for r in read_metrics(run_dir / "metrics.csv")]  # fmt: skip


@pytest.mark.parametrize(
    ("plugin", "message"),
    [("NanReward", "returned non-finite values"), ("WrongShape", "returned shape (4, 1)"),
     ("Raises", "raised ZeroDivisionError: the plugin's own bug")],
)  # fmt: skip
def test_a_bad_reward_plugin_is_one_line_with_exit_2_and_leaves_no_run(
    tmp_path, monkeypatch, capsys, plugin, message
):
    (tmp_path / "plugins.py").write_text(PLUGINS)
    monkeypatch.syspath_prepend(str(tmp_path))
    runs = tmp_path / "runs"
    assert main([*TINY, f"reward=plugins:{plugin}", "generations=2", f"runs_dir={runs}"]) == 2
    assert message in one_error_line(capsys.readouterr().err)
    assert not runs.exists() or not list(runs.iterdir())  # it failed before its first generation


def test_a_default_run_name_is_portable():
    run_dir = run_directory(compose([*TINY, "reward=plugins:NanReward"]))
    assert run_dir.name.startswith("plugins_NanReward-seed0-") and ":" not in run_dir.name


def test_the_run_directory_is_named_first_and_a_short_run_ends_with_its_log_table(tmp_path, capsys):
    assert main([*TINY, "generations=2", "log_interval=10", f"runs_dir={tmp_path}", "name=r"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == f"run directory: {tmp_path / 'r'}"
    assert out.count("best_ever") == 1 and "generations" in out  # log_interval > generations


def test_a_resume_with_nothing_to_do_says_so_and_touches_nothing(tmp_path, capsys):
    assert main([*TINY, "generations=2", f"runs_dir={tmp_path}", "name=r"]) == 0
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir() if p.is_file()}
    assert main([f"resume={tmp_path / 'r'}", "generations=2"]) == 0
    assert "has run 2 generations and generations=2: nothing to do" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir() if p.is_file()} == before


def test_a_full_disk_mid_checkpoint_keeps_the_last_one_exits_1_and_resumes_exactly(
    tmp_path, monkeypatch, capsys
):
    args = [*TINY, "generations=4", "checkpoint_every=1", f"runs_dir={tmp_path}"]
    assert main([*args, "name=straight"]) == 0
    real_save, saves = torch.save, []

    def save_until_the_disk_fills(obj, f, **kw):  # the third checkpoint write fills the disk half-way
        saves.append(kw.get("_use_new_zipfile_serialization") is False)  # a checkpoint, not an SB3 zip
        if saves[-1] and sum(saves) == 3:
            f.write(b"half a checkpoint")
            raise OSError(errno.ENOSPC, "No space left on device")
        real_save(obj, f, **kw)

    monkeypatch.setattr(torch, "save", save_until_the_disk_fills)
    assert main([*args, "name=full"]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "No space left on device" in line and f"resume={tmp_path / 'full'}" in line
    monkeypatch.setattr(torch, "save", real_save)
    run_dir = tmp_path / "full"
    assert torch.load(run_dir / "checkpoint.pt", weights_only=True)["generation"] == 2  # the last whole one
    assert not list(run_dir.glob(".checkpoint.pt.*"))  # no half-written temp file
    assert main([f"resume={run_dir}", "generations=4"]) == 0
    assert rows(run_dir) == rows(tmp_path / "straight")


def test_a_run_whose_directory_is_deleted_stops_with_one_line(tmp_path, monkeypatch, capsys):
    from erl_sb3.utils.io import MetricsCSV

    run_dir, write = tmp_path / "r", MetricsCSV.write

    def delete_then_write(self, row, logger=None):
        if row["generation"] == 2:
            shutil.rmtree(run_dir)
        write(self, row, logger)

    monkeypatch.setattr(MetricsCSV, "write", delete_then_write)
    assert main([*TINY, "generations=4", f"runs_dir={tmp_path}", "name=r"]) == 1
    assert f"the run directory {run_dir} was deleted while the run ran" in one_error_line(
        capsys.readouterr().err
    )


def test_a_mistyped_key_names_the_closest_and_points_to_help(capsys):
    assert main(["ea.populaton_size=3"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "Did you mean 'ea.population_size'" in line and "--help" in line and len(line) < 250


@pytest.mark.parametrize("command", ["train", "evaluate", "experiment", "report", "tune", "convert"])
def test_help_is_plain_text(command, capsys):
    import importlib

    assert importlib.import_module(f"erl_sb3.{command}").main(["--help"]) == 0
    out = capsys.readouterr().out
    assert ":func:`" not in out and ":class:`" not in out and "``" not in out


@pytest.mark.parametrize(("threads", "expected"), [("auto", 1), (2, 2), (None, 3)])
def test_merl_from_python_takes_the_command_lines_thread_rule(threads, expected):
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(3)
        env = MOPBSEnv(scenario="paper")
        model = MultiHeadDQN("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, buffer_size=100)
        MERL(model, env, threads=threads)
        assert torch.get_num_threads() == expected
    finally:
        torch.set_num_threads(before)
