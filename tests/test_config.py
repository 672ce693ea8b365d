"""Command-line overrides in Hydra's grammar, parsed by OmegaConf: numbers, interpolation, + ++ ~."""

import pytest

from erl_sb3.config import ConfigError, compose
from erl_sb3.ea import EAConfig
from erl_sb3.merl import MERLConfig
from erl_sb3.tune import split_overrides
from erl_sb3.utils.config_files import ConfigKeyError, config_options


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
        (
            "train",
            ["population_size: 2000", "reward=<option>:", "paper_flags", "l1", "learner=<option>: critic"],
        ),
        ("tune", ["n_trials: 40", "space=<option>:", "quality"]),
        ("experiment", ["experiment=<option>:", "budget", "seeds"]),
        ("bench", ["benchmarks: buffer, checkpoint, eval"]),
        ("evaluate", ["episodes: 100", "scenario=<option>:"]),
    ],
)
def test_help_lists_keys_groups_and_options(command, listed, capsys):
    import importlib

    assert importlib.import_module(f"erl_sb3.{command}").main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(item in out for item in listed), out


def test_a_learner_preset_sets_its_keys_before_the_overrides():
    critic = compose(["learner=critic"])
    assert critic["learner"] == "critic"
    assert critic["merl"]["variation"] == "qfilter" and critic["dqn"]["dueling"] is True
    assert compose([])["merl"]["variation"] == "ssne"  # learner: null keeps train.yaml's values
    # A key=value override wins wherever it stands on the line.
    assert compose(["dqn.replay_ratio=0.1", "learner=critic"])["dqn"]["replay_ratio"] == 0.1
    assert compose(["learner=critic", "dqn.replay_ratio=0.1"])["dqn"]["replay_ratio"] == 0.1


@pytest.mark.parametrize("name", config_options("learner"))
def test_every_shipped_learner_preset_composes_and_builds_valid_settings(name):
    """Each preset's keys are valid train keys, and its EA and MERL settings pass their checks."""
    cfg = compose([f"learner={name}"])
    EAConfig(**cfg["ea"])
    MERLConfig(**cfg["merl"])
    if name == "plan_restarts":  # the search that holds on fresh seeds (experiment=plan_scale_fresh)
        assert (cfg["ea"]["population_size"], cfg["ea"]["elites"], cfg["ea"]["restart_after"]) == (
            400,
            20,
            300,
        )
        assert cfg["ea"]["init"] == "homing" and cfg["dqn"]["heading"] is True


def test_a_bad_learner_preset_names_the_option_and_the_key(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown learner 'critc'.*Did you mean \['critic'\]"):
        compose(["learner=critc"])
    (tmp_path / "typo.yaml").write_text("dqn: {duelling: true}\n")
    with pytest.raises(ConfigError, match=r"learner=.*typo.yaml: unknown key 'dqn.duelling'.*'dqn.dueling'"):
        compose([f"learner={tmp_path / 'typo.yaml'}"])
    (tmp_path / "typed.yaml").write_text("dqn: {dueling: 1}\n")
    with pytest.raises(ConfigError, match="dqn.dueling=1 has the wrong type"):
        compose([f"learner={tmp_path / 'typed.yaml'}"])
    (tmp_path / "group.yaml").write_text("reward: {name: l2}\n")
    with pytest.raises(ConfigError, match="cannot set 'reward.name'"):
        compose([f"learner={tmp_path / 'group.yaml'}"])
    with pytest.raises(
        ConfigError,
        match=r"learner=3 is invalid: give one of the learner options \['critic', 'plan', 'plan_random', 'plan_restarts'\]",
    ):
        compose(["learner=3"])


def test_a_whole_config_file_keeps_its_values_under_its_learner_preset(tmp_path):
    saved = compose(["learner=critic", "dqn.replay_ratio=0.1"])  # what a run's config.yaml holds
    (tmp_path / "run.yaml").write_text(__import__("yaml").safe_dump(saved))
    assert compose([f"config={tmp_path / 'run.yaml'}"]) == saved  # the preset is not applied again
    again = compose([f"config={tmp_path / 'run.yaml'}", "learner=critic"])  # given on the line: applied
    assert again["dqn"]["replay_ratio"] == 0.005


def test_the_critic_preset_is_the_arm_measured_on_the_default_configuration():
    from erl_sb3.experiment import load_experiment, make_cells

    cells = make_cells(load_experiment(["experiment=default_critic", "seeds=[0]"]))
    measured = compose(next(c for c in cells if c.method == "merl_critic_qfilter").overrides)
    preset = compose(["learner=critic"])
    assert (preset["ea"], preset["dqn"]) == (measured["ea"], measured["dqn"])
