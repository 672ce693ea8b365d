"""Command-line overrides in Hydra's grammar, parsed by OmegaConf: numbers, interpolation, + ++ ~."""

import pytest

from erl_sb3.config import ConfigError, compose
from erl_sb3.tune import split_overrides
from erl_sb3.utils.config_files import ConfigKeyError


def test_numbers_parse_as_yaml_1_2():
    cfg = compose(["dqn.learning_rate=3e-4", "reward.dist_opt=1e4", "ea.mutation_strength=5E-1"])
    assert cfg["dqn"]["learning_rate"] == 3e-4 and cfg["reward"]["dist_opt"] == 1e4
    assert cfg["ea"]["mutation_strength"] == 0.5


def test_a_number_in_a_yaml_file_is_a_float(tmp_path):
    (tmp_path / "r.yaml").write_text("name: l1\ndist_opt: 1.2e4\nscale: 3e3\n")
    assert compose([f"reward={tmp_path / 'r.yaml'}"])["reward"] == {
        "name": "l1",
        "dist_opt": 12000.0,
        "scale": 3000.0,
    }


def test_interpolation_is_resolved_and_type_checked():
    assert compose(["seed=7", "name=run_${seed}"])["name"] == "run_7"
    assert compose(["ea.elites=${seed}", "seed=3"])["ea"]["elites"] == 3  # order does not matter
    with pytest.raises(ConfigError, match="ea.elites='l1' has the wrong type"):
        compose(["ea.elites=${reward.name}"])
    with pytest.raises(ConfigError, match="cannot resolve an interpolation.*nope"):
        compose(["name=${nope}"])
    with pytest.raises(ConfigError, match="cannot parse"):
        compose(["name=${oops"])


def test_delete_add_and_force():
    cfg = compose(["~reward.scale"])
    assert "scale" not in cfg["reward"] and "dist_opt" in cfg["reward"]
    with pytest.raises(ConfigError, match="~ea.elites: train needs this key"):
        compose(["~ea.elites"])
    with pytest.raises(ConfigError, match="~ea: train needs this key"):
        compose(["~ea"])
    with pytest.raises(ConfigKeyError, match="Did you mean 'reward.scale'"):
        compose(["~reward.scal"])
    assert compose(["++reward.scale=500.0"])["reward"]["scale"] == 500.0  # override
    assert compose(["++reward.extra=1"])["reward"]["extra"] == 1  # or add
    with pytest.raises(
        ConfigError, match=r"the key already exists \(set it with reward.scale=\.\.\. or \+\+"
    ):
        compose(["+reward.scale=500.0"])
    with pytest.raises(ConfigError, match="wrong type"):
        compose(["++reward.scale=abc"])  # an existing key keeps its type


def test_config_file_anywhere_on_the_line(tmp_path):
    base = compose(["seed=5"])
    (tmp_path / "best.yaml").write_text(f"{__import__('yaml').safe_dump(base)}")
    assert compose(["ea.elites=7", f"config={tmp_path / 'best.yaml'}"])["seed"] == 5
    assert compose(["ea.elites=7", f"config={tmp_path / 'best.yaml'}"])["ea"]["elites"] == 7
    with pytest.raises(ConfigError, match="config= is given 2 times"):
        compose([f"config={tmp_path / 'best.yaml'}", f"config={tmp_path / 'best.yaml'}"])


def test_a_typo_in_a_tune_key_gets_a_did_you_mean():
    with pytest.raises(ConfigKeyError, match="Did you mean 'n_trials'"):
        split_overrides(["n_trails=3"])
    tune, train = split_overrides(["n_trials=3", "reward=l2", "dqn.learning_rate=3e-4"])
    assert tune["n_trials"] == 3 and train == ["reward=l2", "dqn.learning_rate=3e-4"]


@pytest.mark.parametrize(
    "command, listed",
    [
        ("train", ["population_size: 2000", "reward=<option>:", "paper_flags", "l1"]),
        ("tune", ["n_trials: 40", "space=<option>:", "quality"]),
        ("experiment", ["experiment=<option>:", "budget", "seeds"]),
        ("bench", ["benchmarks: buffer, eval"]),
        ("evaluate", ["episodes: 100", "scenario=<option>:"]),
    ],
)
def test_help_lists_keys_groups_and_options(command, listed, capsys):
    import importlib

    assert importlib.import_module(f"erl_sb3.{command}").main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(item in out for item in listed), out
