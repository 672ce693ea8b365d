"""Bad values are refused up front: every dqn value is checked, and random malformed command lines
and scenario files (Hypothesis) end in exit 2 with a message, never a traceback, and write nothing."""

import collections
import string

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from erl_sb3.config import compose, dotted_items
from erl_sb3.runs import DQN_RULES
from erl_sb3.train import main

#: Cases per property; derandomized, so every CI run tries the same ones.
CASES = 200
#: (property, exit status) -> cases, printed at the end (``pytest tests/test_validation.py -s``).
STATUSES: collections.Counter = collections.Counter()


@pytest.fixture(scope="module", autouse=True)
def print_statuses():
    yield
    print(f"\nexit statuses of the random cases: {dict(STATUSES)}")


SETTINGS = settings(max_examples=CASES, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip


KEYS = sorted(k for k in dotted_items(compose([])) if k not in ("print_config", "runs_dir"))
NASTY = ["", "[]", "{}", "[1, -2]", "null", "~", "true", "-1", "0", "1e-300", "1e309", "nan", "-.inf", ":",
         "a:b", "{a: 1}", "'", "[", "]", "!!python/object:os.system", "&a [*a]", "0x10", "1_000", "2.5"]  # fmt: skip
values = st.one_of(st.sampled_from(NASTY), st.integers(-10**6, 10**6).map(str),
                   st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.text(string.printable, max_size=10))  # fmt: skip
override = st.one_of(
    st.tuples(
        st.sampled_from([*KEYS, "reward", "scenario", "resume", "+extra", "ea", "dqn.nope"]), values
    ).map(lambda kv: f"{kv[0]}={kv[1]}"),
    st.text(string.printable, max_size=8),  # junk that may not even be key=value
)


@SETTINGS
@given(argv=st.lists(override, min_size=1, max_size=4))
def test_random_command_lines_exit_0_or_2_and_never_raise(argv, tmp_path, capsys):
    status = main([*argv, f"runs_dir={tmp_path}", "progress=false", "print_config=true"])
    STATUSES["command line", status] += 1
    out = capsys.readouterr()
    assert status in (0, 2), (argv, out.err)
    assert "Traceback" not in out.err
    if status == 2:
        assert out.err.startswith("error: ")
    assert not list(tmp_path.iterdir())  # print_config trains nothing, and a refusal writes nothing


SCENARIO_KEYS = ["base", "tasks", "n_agents", "comm_range", "speed", "task_radius", "horizon", "obs_scale",
                 "obs_task_flags", "random_tasks", "current", "extends", "nope"]  # fmt: skip
leaf = st.one_of(st.none(), st.booleans(), st.integers(-5, 10**5), st.floats(allow_nan=True),
                 st.text(max_size=5), st.lists(st.floats(-1e5, 1e5), max_size=3),
                 st.lists(st.lists(st.integers(-3, 3), max_size=3), max_size=3))  # fmt: skip
scenario_files = st.one_of(
    st.dictionaries(st.sampled_from(SCENARIO_KEYS), st.one_of(leaf, st.dictionaries(st.text(max_size=6), leaf, max_size=2)),
                    max_size=5).map(lambda d: yaml.safe_dump(d)),
    st.text(max_size=40),  # not YAML, or not a mapping
)  # fmt: skip


@SETTINGS
@given(text=scenario_files)
def test_random_scenario_files_exit_0_or_2_and_never_raise(text, tmp_path, capsys):
    path = tmp_path / "sc.yaml"
    path.write_text(text)
    status = main([f"scenario={path}", f"runs_dir={tmp_path / 'runs'}", "print_config=true"])
    STATUSES["scenario file", status] += 1
    out = capsys.readouterr()
    assert status in (0, 2), (text, out.err)
    assert "Traceback" not in out.err
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("key", sorted(DQN_RULES))
def test_every_dqn_key_refuses_a_bad_value_by_name(key, tmp_path, capsys):
    bad = {"net_arch": "[0]", "head_arch": "[-1]", "heading": "3", "loss": "l1", "train_trunk": "2"}.get(
        key, "-1"
    )
    if key == "gamma":
        bad = "2.0"
    assert main([f"dqn.{key}={bad}", f"runs_dir={tmp_path}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: dqn.{key}=") and "Traceback" not in err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["threads=-3"], "error: threads=-3 is invalid: expected auto, null"),
        (["threads=0"], "error: threads=0 is invalid"),
        (["reward="], "error: reward= is empty: give one of"),
        (["scenario=BROKEN"], "is not valid YAML"),
        (["merl.rl_every=-1"], "error: merl.rl_every=-1 is invalid"),
        (["ea.evaluator=cluster"], "error: ea.evaluator='cluster' is invalid: must be 'local'"),
        (["ea.actors=0"], "error: ea.actors=0 is invalid: must be >= 1"),
        (["merl.rl_explore=-1"], "error: merl.rl_explore=-1 is invalid: must be >= 0"),
        (
            ["merl.rl_explore_epsilon=1.5"],
            "error: merl.rl_explore_epsilon=1.5 is invalid: must be a probability",
        ),
        (["merl.variation=pga"], "archive: set ea.archive_share > 0 (it is 0.0)"),
        (
            ["merl.rl_restart_from=archive"],
            "draws its restarts from the MAP-Elites archive: set ea.archive_share > 0",
        ),
        (["merl.rl_restart_from=worst"], "error: merl.rl_restart_from='worst' is invalid: must be 'best'"),
        (["merl.portfolio_gammas=[0.9,2]"], "error: merl.portfolio_gammas=[0.9, 2] is invalid"),
        (
            ["merl.distill_compile=maybe"],
            "error: merl.distill_compile='maybe' is invalid: must be true, false or auto",
        ),
    ],
)
def test_other_bad_values_exit_2_before_anything_is_written(args, message, tmp_path, capsys):
    broken = tmp_path / "broken.yaml"
    broken.write_text("n_agents: [1, 2\n")
    args = [a.replace("BROKEN", str(broken)) for a in args]
    assert main([*args, f"runs_dir={tmp_path / 'runs'}"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


def test_evaluate_refuses_a_bad_episode_count(tmp_path, capsys):
    from erl_sb3.evaluate import main as evaluate

    assert main(["scenario=paper", "ea.population_size=4", "ea.elites=1", "generations=1", "progress=false",
                 "dqn.buffer_size=1000", f"runs_dir={tmp_path}", "name=r"]) == 0  # fmt: skip
    capsys.readouterr()
    assert evaluate([str(tmp_path / "r"), "episodes=0"]) == 2
    assert "error: episodes=0 is invalid: expected an integer >= 1" in capsys.readouterr().err
