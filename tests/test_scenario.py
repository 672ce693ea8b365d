"""Scenario loading and every bad-input case."""

import dataclasses

import pytest

from erl_sb3.domains.mopbs import make_scenario
from erl_sb3.utils.config_files import config_options


def test_paper_scenario_matches_the_spec_table():
    s = make_scenario("paper")
    assert s.n_agents == 4 and s.n_tasks == 4 and s.comm_range == 20000 and s.speed == 1000
    assert s.task_radius == 1000 and s.horizon == 100 and s.obs_scale == 30000 and s.base == (0, 0)
    assert s.max_global_reward == 8
    for t in s.tasks:
        assert (t[0] ** 2 + t[1] ** 2) ** 0.5 == pytest.approx(30000, abs=0.01)


def test_every_packaged_scenario_loads_and_round_trips(tmp_path):
    import yaml

    assert {"paper", "random", "current", "scale"} <= set(config_options("scenario"))
    for name in config_options("scenario"):
        s = make_scenario(name)
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump(s.to_dict()))
        assert make_scenario(str(path)) == s
        assert make_scenario(s.to_dict()) == s


def test_an_option_file_extends_another_option_of_its_group(tmp_path):
    from erl_sb3.config import ConfigError, compose

    flags = make_scenario("paper_flags")
    assert flags == make_scenario("paper", obs_task_flags=True)
    assert (
        compose(["scenario=paper_flags"])["scenario"] == make_scenario("paper", obs_task_flags=True).to_dict()
    )
    child = tmp_path / "child.yaml"
    child.write_text("extends: paper_flags\nhorizon: 50\n")
    assert make_scenario(str(child)).horizon == 50 and make_scenario(str(child)).obs_task_flags
    nested = tmp_path / "nested.yaml"
    nested.write_text("extends: random\nrandom_tasks: {n_tasks: 6}\n")  # the other random_tasks keys stay
    assert make_scenario(str(nested)).random_tasks == dataclasses.replace(
        make_scenario("random").random_tasks, n_tasks=6
    )
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: papr\n")
    with pytest.raises(ConfigError, match="unknown scenario 'papr': valid options are"):
        compose([f"scenario={bad}"])


@pytest.mark.parametrize("key", ["comm_range", "speed", "task_radius", "obs_scale"])
@pytest.mark.parametrize("value", [0, -1.0])
def test_non_positive_values_are_rejected(key, value):
    with pytest.raises(ValueError, match=rf"scenario\.{key}={value!r} is invalid: must be a number > 0"):
        make_scenario("paper", **{key: value})


@pytest.mark.parametrize("value", [0, -5, 2.5])
def test_bad_horizon(value):
    with pytest.raises(ValueError, match=r"scenario\.horizon=.* must be an integer >= 1"):
        make_scenario("paper", horizon=value)


def test_bad_n_agents():
    with pytest.raises(ValueError, match=r"scenario\.n_agents=0 is invalid"):
        make_scenario("paper", n_agents=0)


@pytest.mark.parametrize("tasks", [[[1.0, 2.0, 3.0]], [1.0, 2.0], "far", [["a", 1.0]]])
def test_tasks_must_be_2d_points(tasks):
    with pytest.raises(ValueError, match=r"scenario\.tasks.*2-D point|list of 2-D points"):
        make_scenario("paper", tasks=tasks)


def test_unknown_key_names_the_nearest_valid_key():
    with pytest.raises(KeyError, match=r"unknown key 'comm_rang'.*Did you mean 'comm_range'"):
        make_scenario("paper", comm_rang=100.0)
    with pytest.raises(KeyError, match=r"'radiuss'.*'radius'"):
        make_scenario("random", random_tasks={"radiuss": [1, 2]})


def test_unknown_scenario_name_lists_options():
    with pytest.raises(ValueError, match=r"unknown scenario 'papr'.*Did you mean \['paper'\]"):
        make_scenario("papr")


def test_warning_when_every_task_is_within_comm_range():
    with pytest.warns(UserWarning, match="every task lies within comm_range"):
        make_scenario("paper", tasks=[[1000.0, 0.0]])


def test_no_tasks_at_all():
    with pytest.raises(ValueError, match="scenario.tasks"):
        make_scenario("paper", tasks=None)
    with pytest.raises(ValueError, match="need at least one task"):
        make_scenario("paper", tasks=[])
