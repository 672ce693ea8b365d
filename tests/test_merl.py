"""MERL as a Python object: the recorded metrics of the CLI, save/load resume, callbacks, learners."""

import csv
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from erl_sb3 import MERL, MOPBSEnv, MultiHeadDQN, make_scenario
from erl_sb3.convert import main as convert_main
from erl_sb3.ea import EAConfig, selection_fitness
from erl_sb3.merl import CloneLearner, Learner, MERLCallback, MERLConfig, make_learner
from erl_sb3.train import main

DATA = Path(__file__).parent / "data"
WALL = {"generation_seconds", "wall_time"}
#: The settings under which tests/data/regression/*.csv were recorded, with the trainer as it was
#: before MERL became an object (commit 2bf4205).
RECORDED = [
    "scenario=paper", "ea.population_size=6", "ea.elites=1", "dqn.buffer_size=20000", "dqn.gradient_steps=10",
    "dqn.batch_size=32", "dqn.net_arch=[16]", "scenario.horizon=30", "progress=false", "checkpoint_every=2",
    "generations=5", "seed=3", "ea.init=default", "dqn.heading=false",  # the train defaults then
]  # fmt: skip
RECORDED_RUNS = {
    "clone_l2": ["reward=l2", "merl.rl_learner=clone", "ea.reach_bonus=0.5"],
    "persistent_difference": ["reward=difference", "merl.rl_learner=persistent", "ea.reach_bonus=0.5"],
    "clone_none": ["reward=none", "merl.rl_learner=clone", "ea.reach_bonus=0.5"],
    "persistent_l1_worst": ["reward=l1", "merl.rl_slot=worst", "merl.rl_learner=persistent"],
}


def metrics(path, like=None):
    """The rows of a metrics.csv without the wall-time columns; with ``like``, only that file's columns
    (the recorded files predate the ``rl_fate`` column)."""
    with open(path, newline="") as f:
        rows = [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]
    if like is not None:
        keep = metrics(like)[0].keys()
        rows = [{k: r[k] for k in keep} for r in rows]
    return rows


def _number(v):
    try:
        return float(v)
    except ValueError:
        return v


def assert_as_recorded(path, recorded):
    """``path``'s metrics equal the ``recorded`` file's, numbers to a relative 1e-6: they were recorded
    on another CPU, whose float reductions round the DQN loss differently in its last bits (3e-8)."""
    rows = [{k: _number(v) for k, v in r.items()} for r in metrics(path, like=recorded)]
    want = [
        {k: pytest.approx(_number(v), rel=1e-6, nan_ok=True) for k, v in r.items()} for r in metrics(recorded)
    ]
    assert rows == want


#: Arms of plan_default, plan_scale and scale at today's train defaults (population cut to 200),
#: recorded in tests/data/regression/domains/ with commit dfd004a, before MOP-BS moved behind the
#: domain protocol: the move changed no number, generation by generation.
DOMAIN_RUNS = {
    "ea_only": ["reward=none", "ea.init=default", "dqn.heading=false"],
    "plan_default_best": ["learner=plan", "reward=none"],
    "plan_scale_best": ["scenario=scale", "learner=plan", "reward=none"],
    "scale_merl_l2": ["scenario=scale", "reward=l2"],
}


@pytest.mark.parametrize("name", sorted(DOMAIN_RUNS))
def test_mopbs_behind_the_domain_protocol_gives_the_numbers_recorded_before_it(tmp_path, name):
    line = ["generations=3", "seed=2", "ea.population_size=200", "ea.elites=10", "threads=1", "progress=false",
            "log_interval=0", "checkpoint_every=3", *DOMAIN_RUNS[name], f"runs_dir={tmp_path}", f"name={name}"]  # fmt: skip
    assert main(line) == 0
    assert_as_recorded(tmp_path / name / "metrics.csv", DATA / "regression" / "domains" / f"{name}.csv")


@pytest.mark.parametrize("name", sorted(RECORDED_RUNS))
def test_cli_metrics_equal_those_recorded_before_the_change(tmp_path, name):
    assert main([*RECORDED, *RECORDED_RUNS[name], f"runs_dir={tmp_path}", f"name={name}"]) == 0
    assert_as_recorded(tmp_path / name / "metrics.csv", DATA / "regression" / f"{name}.csv")


def test_a_format_1_checkpoint_is_refused_converted_on_trust_and_ends_as_recorded(tmp_path, capsys):
    run_dir = tmp_path / "old"
    shutil.copytree(DATA / "checkpoint_v1", run_dir)
    old = (run_dir / "checkpoint.pt").read_bytes()
    assert main([f"resume={run_dir}", "generations=4"]) == 2
    err = capsys.readouterr().err
    assert (
        "holds pickled Python objects" in err
        and f"python -m erl_sb3.convert {run_dir} trust_pickle=true" in err
    )
    assert convert_main([str(run_dir)]) == 2  # converting unpickles: only on the user's word
    assert "pass trust_pickle=true" in capsys.readouterr().err
    assert (run_dir / "checkpoint.pt").read_bytes() == old
    assert convert_main([str(run_dir), "trust_pickle=true"]) == 0
    assert (run_dir / "checkpoint.pt.pickled").read_bytes() == old  # the original is kept
    assert torch.load(run_dir / "checkpoint.pt", weights_only=True)["format"] == 3
    with pytest.raises(ValueError, match=r"converted from checkpoint format 1, .*`python -m erl_sb3.train"):
        MERL.load(run_dir)
    assert main([f"resume={run_dir}", "generations=4"]) == 0
    assert_as_recorded(run_dir / "metrics.csv", DATA / "checkpoint_v1" / "straight_metrics.csv")


def test_a_format_2_checkpoint_of_merl_from_python_converts_and_resumes_as_recorded(tmp_path):
    """tests/data/checkpoint_v2: a MERL from Python saved after 2 generations by erl_sb3 at commit
    2b4ba60, with the rows of 2 more generations that it ran straight on."""
    from erl_sb3.convert import convert
    from erl_sb3.dqn.weights import UnsafeFileError

    shutil.copytree(DATA / "checkpoint_v2", tmp_path / "v2")
    with pytest.raises(UnsafeFileError, match="trust_pickle=true"):
        MERL.load(tmp_path / "v2")
    convert(tmp_path / "v2", trust_pickle=True)
    merl = MERL.load(tmp_path / "v2", device="cpu")
    assert merl.num_generations == 2 and type(merl.learner).__name__ == "PersistentLearner"
    recorder = Recorder()
    merl.learn(2, callback=recorder)
    with open(tmp_path / "rows.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(recorder.rows[0]))
        writer.writeheader()
        writer.writerows(recorder.rows)
    assert_as_recorded(tmp_path / "rows.csv", DATA / "checkpoint_v2" / "straight_metrics.csv")


def test_the_readmes_python_example_runs_as_written(tmp_path, monkeypatch, doc_blocks):
    monkeypatch.chdir(tmp_path)
    (example,) = doc_blocks("README.md", "## From Python")
    namespace = {}
    exec(compile(example, "README.md", "exec"), namespace)
    merl = namespace["merl"]
    assert merl.num_generations == 10 and merl.env_steps > 0
    assert MERL.load(tmp_path / "runs/py", device="cpu").num_generations == 10


def small_merl(reward="l2", learner=None, seed=1, k=8, ea=None, merl=None, **model_kw):
    env = MOPBSEnv(scenario=make_scenario("paper_flags", horizon=30), reward=reward)
    kw = {"policy_kwargs": {"net_arch": [16]}, "gradient_steps": 5, "batch_size": 32, **model_kw}
    model = MultiHeadDQN("MlpPolicy", env, buffer_size=5000, learning_starts=0, seed=seed, **kw)
    ea = EAConfig(population_size=k, elites=2, reach_bonus=0.5, **(ea or {}))
    return MERL(model, env, ea=ea, config=MERLConfig(**(merl or {})), learner=learner)


def rows_of(callback_rows):
    return [{k: v for k, v in r.items() if k not in WALL} for r in callback_rows]


class Recorder(MERLCallback):
    def __init__(self):
        self.rows, self.started, self.ended = [], 0, 0

    def on_training_start(self, merl):
        self.started += 1

    def on_generation_end(self, merl, row):
        self.rows.append(row)

    def on_training_end(self, merl):
        self.ended += 1


#: A persistent critic with every option of issue 18: exploration rollouts, a replay ratio,
#: dueling heads, double-DQN targets and soft target updates.
CRITIC = {
    "merl": {"rl_explore": 2, "rl_explore_epsilon": 0.3, "rl_slot": "worst"}, "replay_ratio": 0.05,
    "policy_kwargs": {"net_arch": [16], "dueling": True}, "double_q": True, "tau": 0.05, "target_update_interval": 1,
}  # fmt: skip


#: Go-Explore restarts: the learner's rollouts from a mid-plan state of the best policy, or from
#: an archive of states.
RESTARTS = {"merl": {"rl_restarts": 2}, "replay_ratio": 0.05}
STATE_RESTARTS = {"merl": {"rl_restarts": 2, "rl_restart_from": "states"}, "replay_ratio": 0.05}


@pytest.mark.parametrize(
    ("learner", "options"),
    [
        ("clone", {}),
        ("persistent", {}),
        ("persistent", CRITIC),
        ("portfolio", CRITIC),
        ("persistent", RESTARTS),
        ("persistent", STATE_RESTARTS),
    ],
)
def test_save_load_resumes_exactly(tmp_path, learner, options):
    straight = Recorder()
    small_merl(learner=learner, **options).learn(4, callback=straight)
    first, second = Recorder(), Recorder()
    merl = small_merl(learner=learner, **options).learn(2, callback=first)
    merl.save(tmp_path)
    del merl
    resumed = MERL.load(tmp_path, device="cpu")
    assert resumed.num_generations == 2 and isinstance(resumed.learner, type(make_learner(learner)))
    resumed.learn(2, callback=second)
    assert rows_of(first.rows + second.rows) == rows_of(straight.rows)
    assert [r["generation"] for r in second.rows] == [2, 3]


def test_a_callback_stops_the_run_and_training_end_still_runs():
    recorder = Recorder()
    merl = small_merl().learn(10, callback=[recorder, lambda merl, row: row["generation"] < 2])
    assert merl.num_generations == 3 and len(recorder.rows) == 3
    assert recorder.started == recorder.ended == 1


def test_best_policy_is_a_new_model_with_the_best_vector_and_leaves_the_run_alone():
    merl = small_merl(learner="persistent").learn(2)
    learner_weights = merl.model.parameters_to_vector()
    rng = torch.get_rng_state()
    policy = merl.best_policy()
    assert policy is not merl.model
    assert torch.equal(policy.parameters_to_vector(), merl.best_vector)
    assert torch.equal(merl.model.parameters_to_vector(), learner_weights)
    assert torch.equal(torch.get_rng_state(), rng)
    g = merl.evaluator.evaluate(merl.best_vector[None], 1, torch.Generator().manual_seed(0)).fitness
    assert float(g[0]) == float(merl.best_scores[0])  # the paper scenario is deterministic


class TwiceLearner(Learner):
    """Clone the champion and take twice the model's gradient steps."""

    def migrate(self, merl, champion):
        merl.model.vector_to_parameters(champion)
        merl.model.train(2 * merl.model.gradient_steps, merl.model.batch_size)
        return merl.model.parameters_to_vector()


def test_a_learner_instance_or_class_is_used():
    merl = small_merl(learner=TwiceLearner).learn(3)
    assert merl.model._n_updates == 3 * 2 * 5
    assert small_merl(learner=CloneLearner()).learn(3).model._n_updates == 3 * 5
    assert small_merl(reward="none").learn(2).model._n_updates == 0  # EA-only: no migration


def test_the_guides_python_example_runs_as_written(tmp_path, monkeypatch, doc_blocks):
    monkeypatch.chdir(tmp_path)
    example, *_ = doc_blocks("docs/guide/python.md")
    namespace = {}
    exec(compile(example, "python.md", "exec"), namespace)
    merl = namespace["merl"]
    assert merl.num_generations >= 11 and merl.env_steps > 0
    assert (
        MultiHeadDQN.load(tmp_path / "runs/py/best_policy.zip").parameters_to_vector().equal(merl.best_vector)
    )


def test_the_guides_learner_and_variation_run_from_the_cli(tmp_path, monkeypatch, doc_blocks):
    _, learner, variation = doc_blocks("docs/guide/python.md")
    (tmp_path / "my_learners.py").write_text(learner)
    (tmp_path / "my_variations.py").write_text(variation)
    monkeypatch.syspath_prepend(str(tmp_path))
    args = [*RECORDED[:-2], "generations=3", "reward=l2", f"runs_dir={tmp_path}", "name=mine"]
    try:
        assert main([*args, "merl.rl_learner=my_learners:ReloadEvery",
                     "merl.variation=my_variations:CriticPicksMutant"]) == 0  # fmt: skip
        resumed = MERL.load(tmp_path / "mine", device="cpu")
    finally:
        sys.modules.pop("my_learners", None)
        sys.modules.pop("my_variations", None)
    assert type(resumed.learner).__name__ == "ReloadEvery"
    assert type(resumed.variation).__name__ == "CriticPicksMutant"
    assert resumed.learner.migrations == 3  # pickled with the checkpoint, state and all


def test_merl_resolves_its_learner_and_variation_names():
    with pytest.raises(ValueError, match="merl.rl_learner='keep' is invalid: must be one of 'clone'"):
        small_merl(merl={"rl_learner": "keep"})
    with pytest.raises(ValueError, match="merl.variation='pderl' is invalid: must be one of 'ssne'"):
        small_merl(merl={"variation": "pderl"})


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("keep", "merl.rl_learner='keep' is invalid: must be one of 'clone'"),
        ("no_such_module:Learner", "cannot load 'no_such_module:Learner'"),
        ("erl_sb3.merl:MERL", "not a Learner subclass"),
    ],
)
def test_bad_learner_is_a_clear_error_before_anything_is_written(tmp_path, capsys, spec, message):
    assert main([f"runs_dir={tmp_path}", f"merl.rl_learner={spec}"]) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


class ChampionLearner(Learner):
    """Sends the champion itself: its migrant must score exactly the champion's G."""

    def migrate(self, merl, champion):
        return champion.clone()


@pytest.mark.parametrize("slot", ["child", "worst"])
def test_the_migrant_meets_the_populations_episodes_and_its_fate_is_logged(slot):
    env = MOPBSEnv(scenario="random", reward="l2")
    model = MultiHeadDQN("MlpPolicy", env, policy_kwargs={"net_arch": []}, buffer_size=5000, seed=2)
    ea = EAConfig(population_size=12, elites=2, episodes=3, reevaluate=True)
    recorder = Recorder()
    MERL(model, env, ea=ea, config=MERLConfig(rl_slot=slot), learner=ChampionLearner()).learn(
        6, callback=recorder
    )
    assert [r["rl_fitness"] for r in recorder.rows] == [r["best_fitness"] for r in recorder.rows]
    assert len({r["best_fitness"] for r in recorder.rows}) > 1  # random episodes: G varies
    fates = [r["rl_fate"] for r in recorder.rows]
    # A child-slot migrant meets selection one generation after it joined; a worst-slot one at once.
    assert fates[0] == ("" if slot == "child" else "elite")
    assert all(f in ("elite", "selected", "discarded") for f in fates[1:])


def test_fates_resume_exactly(tmp_path):
    merl = small_merl(k=6).learn(3)
    merl.save(tmp_path)
    straight, resumed = Recorder(), Recorder()
    merl.learn(3, callback=straight)
    MERL.load(tmp_path, device="cpu").learn(3, callback=resumed)
    assert rows_of(straight.rows) == rows_of(resumed.rows)


def test_tensorboard_steps_are_env_steps(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    assert main([*RECORDED[:-2], "generations=3", "reward=l2", f"runs_dir={tmp_path}", "name=tb"]) == 0
    events = EventAccumulator(str(tmp_path / "tb" / "tb")).Reload()
    steps = [e.step for e in events.Scalars("merl/best_fitness")]
    assert steps == [int(r["env_steps"]) for r in metrics(tmp_path / "tb" / "metrics.csv")]
    assert steps == sorted(steps) and steps[0] > 0


def test_log_interval_prints_sb3_log_tables(capsys):
    small_merl().learn(4, log_interval=2)
    out = capsys.readouterr().out
    assert out.count("| merl/") == 2 and out.count("|    generations") == 2
    assert "|    env_steps" in out and "|    best_fitness" in out and "rl_fate" in out


def test_progress_without_a_terminal_is_a_plain_line_per_interval(capsys):
    small_merl().learn(4, progress_bar=True, log_interval=None)  # pytest's stderr is not a terminal
    err = capsys.readouterr().err
    assert "\r" not in err
    assert [line.split(":")[0] for line in err.splitlines() if line.startswith("generation ")] == [
        "generation 4/4"
    ]
    small_merl().learn(4, progress_bar=True, log_interval=2)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("generation ")]
    assert [line.split(":")[0] for line in lines] == ["generation 2/4", "generation 4/4"]


def test_a_run_logs_its_config_as_tensorboard_hparams_and_env_steps_as_the_step(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    args = ["ea.population_size=8", "ea.elites=2", "generations=2", "dqn.gradient_steps=2", "dqn.batch_size=8",
            "progress=false", f"runs_dir={tmp_path}", "name=tb"]  # fmt: skip
    assert main(args) == 0
    events = EventAccumulator(str(tmp_path / "tb" / "tb"), size_guidance={"tensors": 0})
    events.Reload()
    assert "_hparams_/session_start_info" in events.summary_metadata
    steps = [e.step for e in events.Scalars("merl/best_fitness")]
    rows = list(csv.DictReader((tmp_path / "tb" / "metrics.csv").read_text().splitlines()))
    assert steps == [int(r["env_steps"]) for r in rows]


def test_exploration_rollouts_are_data_counted_in_env_steps_and_never_scored():
    plain, exploring = small_merl(), small_merl(merl={"rl_explore": 3})
    plain.evaluate_population()
    exploring.evaluate_population()
    assert torch.equal(plain.scores, exploring.scores)  # the members' scores are their own
    explored = exploring.env_steps - plain.env_steps
    assert explored > 0 and exploring.model.replay_buffer.n_transitions == exploring.env_steps
    assert exploring.new_transitions == exploring.env_steps
    # The explorers are the learner's network, epsilon-greedy: with a population of copies of it,
    # every stored action is its greedy one unless the explorers have a rate.
    for rate in (0.0, 0.5):
        merl = small_merl(merl={"rl_explore": 2, "rl_explore_epsilon": rate})
        merl.population[:] = merl.model.parameters_to_vector()
        merl.evaluate_population()
        buffer, n = merl.model.replay_buffer, merl.model.replay_buffer.n_transitions
        greedy = merl.model.q_net(torch.as_tensor(buffer.observations[:n, 0])).argmax(-1)
        off = int((torch.as_tensor(buffer.actions[:n, 0]) != greedy).sum())
        assert off == 0 if rate == 0 else off > 0
    none = small_merl(reward="none", merl={"rl_explore": 3})  # EA-only: no learner, nothing explores
    none.evaluate_population()
    assert none.env_steps == plain.env_steps


def test_a_replay_ratio_trains_in_proportion_to_the_new_transitions():
    merl = small_merl(learner="persistent", replay_ratio=0.1)
    merl.evaluate_population()
    stored = merl.new_transitions
    assert stored == merl.model.replay_buffer.n_transitions > 0
    merl.train_model()
    assert merl.model._n_updates == round(0.1 * stored) and merl.new_transitions == 0
    merl.learn(1)  # the migrant's transitions after training count towards the next one
    assert merl.new_transitions > 0


def test_a_run_with_the_map_elites_archive_resumes_exactly(tmp_path):
    """ea.archive_share: the archive is saved with the checkpoint and its draws come from the
    run's generator, so a resumed run repeats the straight one; the best member of every cell
    it filled is in it."""
    options = {"ea": {"archive_share": 0.5, "crossover": "heads"}, "reward": "none"}
    straight = Recorder()
    whole = small_merl(**options).learn(4, callback=straight)
    first, second = Recorder(), Recorder()
    merl = small_merl(**options).learn(2, callback=first)
    merl.save(tmp_path)
    resumed = MERL.load(tmp_path, device="cpu")
    assert len(resumed.archive) == len(merl.archive) > 0
    for key, value in merl.archive.state_dict().items():
        assert torch.equal(resumed.archive.state_dict()[key], value)
    resumed.learn(2, callback=second)
    assert repr(rows_of(first.rows + second.rows)) == repr(rows_of(straight.rows))  # NaN columns too
    state = whole.archive.state_dict()
    best = float(selection_fitness(whole.best_scores[None], whole.ea)[0])
    assert float(state["objective"].max()) == pytest.approx(best)  # the best ever sits in its cell


@pytest.mark.parametrize("init", ["default", "homing"])
def test_the_hold_control_holds_whatever_the_first_population(init):
    merl = small_merl(reward="none", ea={"hold_position": 2, "init": init})
    merl.evaluate_population()
    assert merl.scores[:2, 0].tolist() == [4.0, 4.0]  # every robot connected, no task: G = n_agents
    assert merl.scores[:2, 1].tolist() == [0.0, 0.0]
    assert not torch.equal(merl.population[2], merl.population[0])


def test_the_portfolio_trains_every_critic_and_migrates_the_ucb_choice():
    """Four critics (three discounts and Monte-Carlo targets) start from the first champion and all
    move; each is tried once in turn, then UCB1 picks; the model holds the chosen critic."""
    merl = small_merl(learner="portfolio").learn(6)
    learner = merl.learner
    assert learner.online.shape == (4, merl.population.shape[1])
    assert sum(learner.counts) == 6 and min(learner.counts) >= 1
    assert torch.equal(merl.model.parameters_to_vector(), learner.online[learner.chosen])
    heads = merl.model.parameters_to_vector().numel() - sum(
        p.numel() for p in merl.model.q_net.trunk.parameters()
    )
    moved = (learner.online[:, -heads:] - learner.online[:, -heads:].mean(0)).abs().amax(1)
    assert bool((moved > 0).all())  # different discounts and targets: different critics
    assert learner.choose(0.0) == max(range(4), key=lambda k: learner.sums[k] / learner.counts[k])


def test_ucb_tries_each_critic_then_weighs_means_against_counts():
    from erl_sb3.merl.learners import PortfolioLearner

    learner = PortfolioLearner()
    learner.counts, learner.sums = [1, 0, 2], [5.0, 0.0, 12.0]
    assert learner.choose(1.0) == 1  # untried first
    learner.counts, learner.sums = [1, 10, 10], [5.0, 60.0, 50.0]
    assert learner.choose(0.0) == 1  # the best mean (6.0)
    assert learner.choose(1.0) == 0  # 5 + sqrt(2 ln 21) beats 6 + sqrt(2 ln 21 / 10)


def test_portfolio_settings_are_checked():
    with pytest.raises(ValueError, match=r"merl.portfolio_gammas=\[0.9, 1.5\] is invalid: must be a list"):
        MERLConfig(portfolio_gammas=[0.9, 1.5])
    with pytest.raises(ValueError, match="no critic left"):
        MERLConfig(portfolio_gammas=[], portfolio_mc=False)
    with pytest.raises(ValueError, match="merl.portfolio_ucb=-1"):
        MERLConfig(portfolio_ucb=-1)
    assert MERLConfig(portfolio_gammas=[0.5]).portfolio_gammas == (0.5,)


def test_restarts_from_the_archive_start_from_an_elites_episodes(monkeypatch):
    """merl.rl_restart_from=archive: the rollout the restarts go on from is that of the elite the
    archive draws over its cells (with the run's generator), not the best policy's; without an
    archive it is refused by name."""
    options = {"ea": {"archive_share": 0.5}, "merl": {"rl_restarts": 2, "rl_restart_from": "archive"}}
    merl, drawn, rolled = small_merl(learner="persistent", **options), [], []
    sample, evaluate = merl.archive.sample, merl.evaluator.evaluate

    def draw(n, generator):
        out = sample(n, generator)
        drawn.append(out[0])
        return out

    def spy(pop, *args, keep_history=False, **kwargs):
        if keep_history:
            rolled.append(pop.clone())
        return evaluate(pop, *args, keep_history=keep_history, **kwargs)

    monkeypatch.setattr(merl.archive, "sample", draw)
    monkeypatch.setattr(merl.evaluator, "evaluate", spy)
    merl.learn(3)
    drawn = [d for d in drawn if len(d) == 1]  # the EA's second parents come in draws of several
    assert len(rolled) == len(drawn) > 0
    assert all(torch.equal(r, d) for r, d in zip(rolled, drawn, strict=True))
    with pytest.raises(
        ValueError, match="merl.rl_restart_from=archive draws its restarts from the MAP-Elites archive"
    ):
        small_merl(merl={"rl_restart_from": "archive"})
    with pytest.raises(ValueError, match="merl.rl_restart_from='last' is invalid"):
        MERLConfig(rl_restart_from="last")


def test_restarts_from_an_archive_of_states_start_from_its_states_at_their_own_times(monkeypatch):
    """merl.rl_restart_from=states: the restarts start from states drawn over the cells of the
    archive of states (each episode at its own time), which the best policy's rollout and the
    restarts' own fill with the earliest state of each cell."""
    merl, draws, starts = small_merl(learner="persistent", **STATE_RESTARTS), [], []
    archive, draw, evaluate = merl.state_archive, merl.state_archive.draw, merl.evaluator.evaluate

    def recorded_draw(n, generator):
        draws.append(archive.state_dict()["solution"])  # what the archive held when it was drawn from
        return draw(n, generator)

    def spy(pop, *args, start=None, **kwargs):
        if start is not None and isinstance(start.t, torch.Tensor):  # not the generation's new episodes
            starts.append(start)
        return evaluate(pop, *args, start=start, **kwargs)

    monkeypatch.setattr(archive, "draw", recorded_draw)
    monkeypatch.setattr(merl.evaluator, "evaluate", spy)
    merl.learn(4)
    assert len(starts) == len(draws) > 0 and len(archive) > 1
    for start, held in zip(starts, draws, strict=True):
        assert isinstance(start.t, torch.Tensor) and start.t.shape == (merl.ea.episodes,)
        assert bool((start.t < merl.sim.horizon - 1).all()) and bool(start.alive.any(1).all())
        flat = torch.cat([start.pos.flatten(1), start.alive.float(), start.done_tasks.float(),
                          start.tasks.flatten(1), start.t[:, None].float()], 1)  # fmt: skip
        assert all(bool((held == row).all(1).any()) for row in flat)  # archived states
    # Each cell keeps the earliest state seen there: its objective is minus the time.
    state = archive.state_dict()
    torch.testing.assert_close(state["objective"], -state["solution"][:, -1].double())


def test_restarts_roll_the_learner_on_from_a_mid_episode_state_and_store_it():
    """Once the learner has trained, each generation adds the best policy's rollout and
    rl_restarts learner rollouts from one of its mid-episode steps: more env steps and stored
    transitions than the same run without them, with the episodes' returns known."""
    plain, restarts = (small_merl(learner="persistent", merl={"rl_restarts": r}).learn(3) for r in (0, 3))
    assert restarts.env_steps > plain.env_steps
    assert restarts.model.replay_buffer.n_transitions > plain.model.replay_buffer.n_transitions
    buf = restarts.model.replay_buffer
    assert np.isfinite(buf.returns[: buf.pos]).all()


def test_a_stalled_population_starts_over_and_the_run_keeps_its_best_and_resumes_exactly(tmp_path):
    """ea.restart_after: once the best selection fitness has not risen in that many generations
    the population is a fresh first one (all unscored), the run's best policy and the learner's
    network stay, and a resumed run repeats the straight one, restart counters and all."""
    options = {"ea": {"restart_after": 2, "init": "homing"}, "reward": "l2", "learner": "persistent"}
    straight = Recorder()
    whole = small_merl(**options)
    restarted = []
    best = []

    def watch(merl, row):
        best.append(float(merl.best_scores[0]))
        if row["restarts"] > (restarted[-1][1] if restarted else 0):
            learner = merl.model.parameters_to_vector()
            restarted.append((row["generation"], row["restarts"], merl.scores[:, 0].isnan().all().item()))
            assert torch.equal(learner, merl.model.parameters_to_vector())

    whole.learn(12, callback=[straight, watch])
    assert restarted, "no restart in 12 generations with restart_after=2"
    assert all(unscored for *_, unscored in restarted)
    assert best == sorted(best)  # the best ever never drops across restarts
    assert [r["restarts"] for r in straight.rows] == sorted(r["restarts"] for r in straight.rows)
    cut = restarted[0][0] + 1  # stop right after a restart: the fresh population is in the checkpoint
    first, second = Recorder(), Recorder()
    merl = small_merl(**options).learn(cut, callback=first)
    merl.save(tmp_path)
    resumed = MERL.load(tmp_path, device="cpu")
    assert (resumed.restarts, resumed.stagnant) == (merl.restarts, merl.stagnant)
    resumed.learn(12 - cut, callback=second)
    assert repr(rows_of(first.rows + second.rows)) == repr(rows_of(straight.rows))


def test_restart_after_must_be_a_count():
    with pytest.raises(ValueError, match=r"ea.restart_after=-1 .*>= 0"):
        EAConfig(restart_after=-1)
