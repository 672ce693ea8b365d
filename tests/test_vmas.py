"""VMAS as a domain: its score held to a plain loop over ``vmas.make_env``, seeding, bad input,
decentralized heads, and training from Python and the command line, resumed exactly."""

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch
from erl_sb3.rewards import make_reward

from erl_sb3.config import compose
from erl_sb3.domains import DomainError, make_domain
from erl_sb3.domains.vmas import scenario_config
from erl_sb3.dqn import MultiHeadDQN
from erl_sb3.dqn.stacked import StackedQ
from erl_sb3.ea import EAConfig, PopulationEvaluator
from erl_sb3.evaluate import main as evaluate_main
from erl_sb3.merl import MERL
from erl_sb3.train import build, main, parse_cli, train

vmas = pytest.importorskip("vmas")

TINY = [
    "domain=vmas", "ea.population_size=6", "ea.elites=1", "ea.tournament_size=2", "dqn.buffer_size=20000",
    "dqn.gradient_steps=5", "dqn.batch_size=32", "dqn.net_arch=[16]", "scenario.horizon=20", "eval_episodes=4",
    "progress=false", "checkpoint_every=1",
]  # fmt: skip
WALL = {"generation_seconds", "wall_time"}


def navigation(horizon: int = 20):
    """BenchMARL's navigation task (3 agents), ``horizon`` steps."""
    return make_domain({"domain": "vmas", "scenario": {**scenario_config("navigation"), "horizon": horizon}})


def model_on(domain, seed: int = 0, **policy):
    policy = {"net_arch": [16], "decentralized": True, **policy}
    return MultiHeadDQN(
        "MlpPolicy", domain.make_env("env"), buffer_size=1000, seed=seed, policy_kwargs=policy
    )


def metrics(run_dir):
    with open(Path(run_dir) / "metrics.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]


def test_the_score_is_benchmarls_mean_episode_return_of_a_plain_vmas_loop():
    """Each agent's return up to its episode's end (navigation: every agent on its goal) or the
    horizon, averaged over the agents, then over the episodes; the domain's batch of one policy's
    E episodes is the plain loop's batch, from the same seed."""
    domain, episodes = navigation(horizon=30), 5
    model = model_on(domain)
    ev = PopulationEvaluator(domain, model.q_net).evaluate(
        model.parameters_to_vector()[None], episodes, torch.Generator().manual_seed(3)
    )
    seed = domain.draw(episodes, torch.Generator().manual_seed(3)).seed
    env = vmas.make_env("navigation", num_envs=episodes, continuous_actions=False, **domain.kwargs)
    obs = env.reset(seed=seed)
    returns, running = torch.zeros(episodes, domain.n_agents), torch.ones(episodes, dtype=torch.bool)
    for _ in range(30):
        with torch.no_grad():
            actions = model.q_net(torch.cat(obs, -1)).argmax(-1)
        obs, rewards, dones, _ = env.step(list(actions.unbind(1)))
        returns += torch.stack(rewards, -1) * running.unsqueeze(-1)
        running &= ~dones
    assert ev.episode_fitness[0].tolist() == pytest.approx(returns.mean(1).tolist(), abs=1e-5)
    assert ev.fitness.item() == pytest.approx(returns.mean().item(), abs=1e-5)
    assert ev.names == ("return", "success")


def test_same_seed_same_numbers_and_torchs_global_generator_is_left_alone():
    domain = navigation()
    model = model_on(domain)
    evaluator = PopulationEvaluator(domain, model.q_net, make_reward("env"))
    pop = torch.randn(3, StackedQ(model.q_net).dim) * 0.3
    state = torch.get_rng_state()
    a = evaluator.evaluate(pop, 2, torch.Generator().manual_seed(1), epsilon=0.2, collect=True)
    assert torch.equal(torch.get_rng_state(), state)
    b = evaluator.evaluate(pop, 2, torch.Generator().manual_seed(1), epsilon=0.2, collect=True)
    c = evaluator.evaluate(pop, 2, torch.Generator().manual_seed(2), epsilon=0.2, collect=True)
    assert torch.equal(a.scores, b.scores) and torch.equal(a.transitions.rewards, b.transitions.rewards)
    assert not torch.equal(a.scores, c.scores)
    # The env's rewards label the transitions; every live step is one.
    assert a.transitions.rewards.shape == (a.env_steps, 3) and a.env_steps == 3 * 2 * 20
    assert bool(a.transitions.rewards.abs().sum() > 0)


def test_decentralized_heads_read_their_own_agents_observation():
    domain = navigation()
    q = model_on(domain).q_net
    obs = torch.randn(4, domain.obs_dim)
    for agent in range(domain.n_agents):
        moved = obs.clone()
        moved[:, agent * domain.obs_size : (agent + 1) * domain.obs_size] += 1.0
        changed = (q(moved) - q(obs)).abs().sum((0, 2)) > 0
        assert changed.tolist() == [i == agent for i in range(domain.n_agents)]
    stacked = StackedQ(q)
    for head_arch in ([], [8]):  # fused linear heads, and MLP heads
        q = model_on(domain, head_arch=head_arch).q_net
        stacked = StackedQ(q)
        vector = torch.cat([p.detach().flatten() for p in q.parameters()])[None]
        assert torch.allclose(stacked.q_values(stacked.layers(vector), obs[None])[0], q(obs), atol=1e-6)


def test_td_steps_move_the_heads_and_leave_the_shared_trunk():
    domain = navigation()
    model = model_on(domain, seed=1)
    model.batch_size = 32
    merl = MERL(model, ea=EAConfig(population_size=4, elites=1, tournament_size=2), seed=0)
    merl.evaluate_population()  # the population's transitions fill the buffer
    trunk = [p.detach().clone() for p in model.q_net.trunk.parameters()]
    heads = [p.detach().clone() for p in model.q_net.heads.parameters()]
    model.train(20, 32)
    assert all(torch.equal(a, b) for a, b in zip(trunk, model.q_net.trunk.parameters(), strict=True))
    assert any(not torch.equal(a, b) for a, b in zip(heads, model.q_net.heads.parameters(), strict=True))


@pytest.mark.parametrize(
    ("spec", "says"),
    [
        ({"name": "no_such_scenario"}, "VMAS has no scenario 'no_such_scenario'"),
        ({"name": "simple_speaker_listener"}, "the same count for every agent"),
        ({"name": "navigation", "horizon": 0}, "scenario.horizon=0"),
        ({"name": "navigation", "no_such_setting": 1}, "refused its settings"),
    ],
)
def test_a_scenario_the_heads_cannot_run_is_refused_by_name(spec, says):
    with pytest.raises(DomainError, match=says):
        make_domain({"domain": "vmas", "scenario": spec})


def test_without_vmas_the_error_names_the_extra(monkeypatch):
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None if name == "vmas" else find_spec(name))
    with pytest.raises(DomainError, match=r"pip install 'erl-sb3\[vmas\]'"):
        navigation()


@pytest.mark.parametrize(
    ("override", "says"),
    [
        ("reward=l1", "reward 'l1' is for the mopbs domain"),
        ("ea.init=homing", "ea.init=homing is not available on the vmas domain"),
        ("ea.reach_bonus=0.5", "ea.reach_bonus=0.5 is not available"),
        ("merl.rl_restarts=2", "merl.rl_restarts is not available"),
        ("dqn.heading=true", "dqn.heading=true needs MOP-BS's 8 compass moves"),
        ("scenario=no_such_scenario", "VMAS has no scenario"),
    ],
)
def test_the_command_line_refuses_mopbs_options_on_vmas_in_one_line(tmp_path, capsys, override, says):
    assert main([*TINY, f"runs_dir={tmp_path}", override]) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())  # refused before anything was written


def test_domain_vmas_brings_its_own_defaults_and_the_command_line_wins():
    cfg = compose(["domain=vmas"])
    assert cfg["scenario"]["name"] == "navigation" and cfg["scenario"]["n_agents"] == 3  # BenchMARL's task
    assert cfg["reward"]["name"] == "env" and cfg["ea"]["init"] == "default" and cfg["dqn"]["decentralized"]
    cfg = compose(["domain=vmas", "scenario=balance", "reward=none", "ea.population_size=7"])
    assert cfg["scenario"]["n_agents"] == 4 and cfg["reward"]["name"] == "none"
    assert cfg["ea"]["population_size"] == 7
    assert compose(["domain=vmas", "scenario=dropout"])["scenario"] == {
        "name": "dropout",
        "horizon": 100,
        "fitness": "return",
        "actions": "discrete",
    }
    assert compose([])["domain"] == "mopbs" and compose([])["scenario"]["n_agents"] == 4


def test_train_evaluate_and_resume_exactly_from_the_command_line(tmp_path, capsys):
    straight = metrics(train(parse_cli([*TINY, f"runs_dir={tmp_path}", "name=straight", "generations=3"])))
    half = train(parse_cli([*TINY, f"runs_dir={tmp_path}", "name=half", "generations=2"]))
    assert main([f"resume={half}", "generations=3"]) == 0
    assert metrics(half) == straight
    assert set(straight[0]) >= {"champion_success", "eval_score", "env_steps"}
    assert int(straight[-1]["env_steps"]) > int(straight[0]["env_steps"]) > 0
    assert (half / "trajectory.png").exists()
    capsys.readouterr()
    assert evaluate_main([str(half), "episodes=3"]) == 0
    out = capsys.readouterr().out
    assert "return_mean" in out and "success_mean" in out
    assert evaluate_main([str(half), "domain=mopbs"]) == 2
    assert "is a vmas policy" in capsys.readouterr().err


def test_the_rl_only_baseline_runs_on_vmas(tmp_path):
    run_dir = train(parse_cli([*TINY, f"runs_dir={tmp_path}", "name=dqn", "algorithm=dqn", "generations=2",
                               "rl_only.steps_per_generation=40", "rl_only.learning_starts=20"]))  # fmt: skip
    rows = metrics(run_dir)
    assert [r["env_steps"] for r in rows] == ["40", "80"] and "eval_score" in rows[0]


def test_the_guides_vmas_example_runs(doc_blocks):
    (example,) = doc_blocks("docs/guide/domains.md", "## VMAS")
    namespace = {}
    exec(compile(example, "domains.md", "exec"), namespace)
    assert namespace["merl"].num_generations == 2


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["balance", "sampling", "dispersion"])
def test_benchmarls_other_tasks_train_and_resume_exactly(tmp_path, scenario):
    line = [*TINY, f"runs_dir={tmp_path}", f"scenario={scenario}", "scenario.horizon=10"]
    straight = metrics(train(parse_cli([*line, "name=straight", "generations=2"])))
    half = train(parse_cli([*line, "name=half", "generations=1"]))
    assert main([f"resume={half}", "generations=2"]) == 0
    assert metrics(half) == straight


def test_the_sparse_team_measure_can_be_the_fitness():
    """navigation's success: every agent on its goal, once, by the episode's end; as the fitness
    it comes first, the return second. A task without one refuses it by name."""
    config = {**scenario_config("navigation"), "horizon": 30, "agent_radius": 0.1}
    sparse = make_domain({"domain": "vmas", "scenario": {**config, "fitness": "success"}})
    assert sparse.score_names == ("success", "return") and sparse.champion_scores == ("return",)
    assert make_domain(sparse.spec()).score_names == sparse.score_names  # what a run and its env rebuild
    assert sparse.make_env().domain.score_names == sparse.score_names
    cfg = compose(["domain=vmas", "scenario.fitness=success", "ea.population_size=4", "ea.elites=1"])
    assert build(cfg).domain.score_names == ("success", "return")  # from the command line
    dense = make_domain({"domain": "vmas", "scenario": config})
    model = model_on(dense)
    pop = torch.randn(4, StackedQ(model.q_net).dim) * 0.3
    a = PopulationEvaluator(dense, model.q_net).evaluate(pop, 3, torch.Generator().manual_seed(0))
    b = PopulationEvaluator(sparse, model.q_net).evaluate(pop, 3, torch.Generator().manual_seed(0))
    assert torch.equal(a.episode_scores, b.episode_scores.flip(-1))  # the same episodes, columns swapped
    assert set(b.episode_fitness.unique().tolist()) <= {0.0, 1.0}
    # an ended episode is a success: navigation ends only with every agent on its goal
    final = a.final
    assert torch.equal(final.succeeded, ~final.alive.any(-1))
    with pytest.raises(DomainError, match="scenario.fitness='success' is invalid"):
        make_domain({"domain": "vmas", "scenario": {**scenario_config("sampling"), "fitness": "success"}})


def test_the_references_are_the_random_walk_and_the_hold_position_control():
    domain = navigation()
    refs = domain.references(episodes=8)
    assert set(refs) == {"random", "hold"} and refs == domain.references(episodes=8)  # seeded
    assert refs["hold"] == 0.0  # standing still: no progress, no collision, no goal


def test_a_study_tunes_merl_on_vmas(tmp_path):
    from optuna.trial import TrialState

    from erl_sb3.tune import run_study

    args = [*TINY, "generations=2", f"runs_dir={tmp_path}", "study=v", "n_trials=2", "seeds=[0]", "space=rl",
            "pruner=none"]  # fmt: skip
    study = run_study(args)
    complete = [t for t in study.trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 2 and all(t.params for t in complete)
    assert all(np.isfinite(t.value) for t in complete)  # the best return a trial reached


def test_merl_load_keeps_the_evaluation_episodes(tmp_path):
    domain = navigation()
    merl = MERL(model_on(domain), domain, ea=EAConfig(population_size=4, elites=1, tournament_size=2),
                reward="env", seed=0, eval_episodes=3)  # fmt: skip
    merl.learn(1)
    merl.save(tmp_path)
    again = MERL.load(tmp_path)
    assert again.eval_episodes == 3 and again.generation()["eval_score"] == merl.generation()["eval_score"]
