"""VMAS with continuous actions (``scenario.actions=continuous``: each agent's 2-D force): the
domain held to a plain VMAS loop, the spaces and bad input, MultiHeadTD3's box actor and critics,
the buffer's per-agent width, training from the command line resumed exactly, the critic-guided
options, and BenchMARL's peers told to take continuous actions."""

import csv
import math
from pathlib import Path

import pytest
import torch
import yaml
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.torch_layers import FlattenExtractor

from erl_sb3.config import ConfigError
from erl_sb3.domains import make_domain
from erl_sb3.domains.vmas import scenario_config
from erl_sb3.dqn.buffers import MultiAgentReplayBuffer
from erl_sb3.dqn.weights import load_policy
from erl_sb3.ea import EAConfig, PopulationEvaluator
from erl_sb3.merl import MERL
from erl_sb3.td3 import MultiHeadTD3
from erl_sb3.td3.policies import MultiHeadActor
from erl_sb3.train import main, parse_cli, train, validate

vmas = pytest.importorskip("vmas")

TINY = [
    "domain=vmas", "scenario.actions=continuous", "ea.population_size=6", "ea.elites=1", "ea.tournament_size=2",
    "td3.buffer_size=20000", "td3.gradient_steps=5", "td3.batch_size=32", "td3.net_arch=[16]",
    "td3.critic_arch=[16]", "scenario.horizon=20", "eval_episodes=4", "progress=false", "checkpoint_every=1",
]  # fmt: skip
WALL = {"generation_seconds", "wall_time"}


def domain_of(name: str = "navigation", horizon: int = 20):
    scenario = {**scenario_config(name), "horizon": horizon, "actions": "continuous"}
    return make_domain({"domain": "vmas", "scenario": scenario})


def td3_on(domain, seed: int = 0, **policy):
    policy = {"net_arch": [16], "decentralized": True, "action_size": domain.action_size, **policy}
    return MultiHeadTD3(
        "MlpPolicy", domain.make_env("env"), buffer_size=2000, batch_size=32, seed=seed, learning_starts=0,
        policy_kwargs={**policy, "net_arch": {"pi": policy["net_arch"], "qf": [16]}},
    )  # fmt: skip


def metrics(run_dir):
    with open(Path(run_dir) / "metrics.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]


def test_the_domain_is_a_plain_vmas_loop_of_the_actors_forces():
    """Each agent's 2-D force, tanh of its head times VMAS's u_range, stepped as a plain loop over
    ``vmas.make_env(continuous_actions=True)`` steps it, from the same seed: the same returns."""
    domain, episodes = domain_of(horizon=30), 5
    assert domain.continuous and domain.action_size == 2 and domain.action_bound == 1.0
    assert domain.action_space(domain.n_agents).shape == (6,) and domain.n_actions == 2
    actor = td3_on(domain).actor
    ev = PopulationEvaluator(domain, actor).evaluate(
        torch.cat([p.detach().flatten() for p in actor.parameters()])[None],
        episodes,
        torch.Generator().manual_seed(3),
    )
    seed = domain.draw(episodes, torch.Generator().manual_seed(3)).seed
    env = vmas.make_env(
        "navigation", num_envs=episodes, continuous_actions=True, clamp_actions=True, **domain.kwargs
    )
    obs = env.reset(seed=seed)
    returns, running = torch.zeros(episodes, domain.n_agents), torch.ones(episodes, dtype=torch.bool)
    for _ in range(30):
        with torch.no_grad():
            forces = actor(torch.cat(obs, -1)).view(episodes, domain.n_agents, 2)  # scaled: u_range is 1
        obs, rewards, dones, _ = env.step(list(forces.unbind(1)))
        returns += torch.stack(rewards, -1) * running.unsqueeze(-1)
        running &= ~dones
    assert ev.episode_fitness[0].tolist() == pytest.approx(returns.mean(1).tolist(), abs=1e-5)


def test_the_gymnasium_env_checks_and_bad_forces_are_refused_by_name():
    domain = domain_of()
    env = domain.make_env("env")
    check_env(env, skip_render_check=True)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected \(6,\), numbers in \[-1, 1\]"):
        env.step([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"expected \(6,\)"):
        env.step([0.0, 0.0, 0.0])
    random = domain.random_actions((500, 6), torch.Generator().manual_seed(0))
    assert random.abs().max() <= 1.0 and random.std() > 0.5
    refs = domain.references(episodes=8)
    assert set(refs) == {"random", "hold"} and refs["hold"] == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(
        Exception, match=r"scenario.actions='forces' is invalid: choose discrete or continuous"
    ):
        make_domain({"domain": "vmas", "scenario": {"name": "navigation", "actions": "forces"}})
    assert (
        make_domain(domain.spec()).spec() == domain.spec()
        and domain.spec()["scenario"]["actions"] == "continuous"
    )


def test_the_box_actor_squashes_each_heads_forces_and_the_critic_reads_them_raw():
    domain = domain_of()
    model = td3_on(domain)
    actor, critic = model.actor, model.critic
    assert [head[-1].out_features for head in actor.heads] == [2, 2, 2] and not actor.periodic
    assert critic.q_networks[0][0].in_features == domain.obs_dim + 6  # the features and the 6 forces
    obs = torch.randn(7, domain.obs_dim) * 3
    with torch.no_grad():
        latent = actor.latent(obs)
        values = actor.head_values(latent)
        assert torch.equal(actor(obs), torch.tanh(values).flatten(1))
    assert model.greedy_actions(obs).abs().max() <= domain.action_bound
    with pytest.raises(ValueError, match="action_size=4 is invalid"):
        td3_on(domain, action_size=4)
    with pytest.raises(ValueError, match="one angle per agent"):
        td3_on(domain, action_size=None)
    heading_actor = MultiHeadActor(
        actor.observation_space, spaces.Box(-math.pi, math.pi, (3,)), FlattenExtractor(actor.observation_space),
        domain.obs_dim, net_arch=[16],
    )  # fmt: skip
    with pytest.raises(ValueError, match="actions are 2 values per agent, and the actor's are headings"):
        PopulationEvaluator(domain, heading_actor)


def test_smoothing_clips_a_box_and_each_head_ascends_its_own_agents_value():
    domain = domain_of()
    model = td3_on(domain)
    a = torch.tensor([[0.9, -0.95, 0.0, 0.2, 1.0, -1.0]])
    noise = torch.tensor([[0.4, -0.4, 0.1, 0.1, 0.0, 0.0]])
    assert torch.allclose(model.smoothed_actions(a, noise), torch.tensor([[1.0, -1.0, 0.1, 0.3, 1.0, -1.0]]))
    merl = MERL(model, ea=EAConfig(population_size=4, elites=1, tournament_size=2), seed=0)
    merl.evaluate_population()
    data = model.replay_buffer.sample(16)
    assert data.actions.shape == (16, 6) and data.rewards.shape == data.alive.shape == (16, 3)
    weights = torch.ones(16, 3) / 16
    losses = model.actor_losses(data, weights)
    with torch.no_grad():  # by hand: agent i's two values from the actor, the others' held
        full = model.actor(data.observations)
        expected = []
        for i in range(3):
            q = model.critic.q1_forward(data.observations, full)[:, i]
            expected.append(-(q * weights[:, i]).sum())
    assert torch.allclose(losses, torch.stack(expected), atol=1e-6)
    grads = []
    for i in range(3):
        model.actor.zero_grad()
        losses[i].backward(retain_graph=True)
        grads.append([h[-1].weight.grad.abs().sum().item() if h[-1].weight.grad is not None else 0.0
                      for h in model.actor.heads])  # fmt: skip
    for i in range(3):  # head j moves only on agent j's loss
        assert [g > 0 for g in grads[i]] == [j == i for j in range(3)]


def test_td3_steps_move_the_heads_and_critics_and_save_load_round_trips(tmp_path):
    domain = domain_of()
    model = td3_on(domain, seed=1)
    merl = MERL(model, ea=EAConfig(population_size=4, elites=1, tournament_size=2), seed=0)
    merl.evaluate_population()
    trunk = [p.detach().clone() for p in model.actor.trunk.parameters()]
    heads = [p.detach().clone() for p in model.actor.heads.parameters()]
    critic = [p.detach().clone() for p in model.critic.parameters()]
    model.train(10, 32)
    assert all(torch.equal(a, b) for a, b in zip(trunk, model.actor.trunk.parameters(), strict=True))
    assert any(not torch.equal(a, b) for a, b in zip(heads, model.actor.heads.parameters(), strict=True))
    assert any(not torch.equal(a, b) for a, b in zip(critic, model.critic.parameters(), strict=True))
    model.save(tmp_path / "m.zip")
    loaded = load_policy(tmp_path / "m.zip", env=domain.make_env("env"))
    assert isinstance(loaded, MultiHeadTD3) and loaded.actor.action_size == 2
    assert torch.equal(loaded.parameters_to_vector(), model.parameters_to_vector())


def test_the_buffer_keeps_each_agents_forces_and_refuses_a_width_that_does_not_divide():
    domain = domain_of()
    space = domain.make_env("env")
    buffer = MultiAgentReplayBuffer(10, space.observation_space, space.action_space, action_size=2)
    assert buffer.actions.shape == (10, 1, 6) and buffer.rewards.shape == (10, 1, 3)
    with pytest.raises(ValueError, match="action_size=4 is invalid"):
        MultiAgentReplayBuffer(10, space.observation_space, space.action_space, action_size=4)


def test_train_evaluate_and_resume_exactly_from_the_command_line(tmp_path, capsys):
    straight = metrics(train(parse_cli([*TINY, f"runs_dir={tmp_path}", "name=straight", "generations=3"])))
    half = train(parse_cli([*TINY, f"runs_dir={tmp_path}", "name=half", "generations=2"]))
    assert main([f"resume={half}", "generations=3"]) == 0
    assert metrics(half) == straight
    assert float(straight[-1]["dqn_loss"]) > 0 and int(straight[-1]["env_steps"]) > 0
    capsys.readouterr()
    from erl_sb3.evaluate import main as evaluate_main

    assert evaluate_main([str(half), "episodes=3"]) == 0
    assert "return_mean" in capsys.readouterr().out


@pytest.mark.parametrize(
    "options",
    [
        ["merl.rl_learner=distill"],
        ["merl.rl_learner=clone", "merl.variation=qfilter", "merl.variation_share=0.5"],
        ["merl.rl_learner=persistent", "merl.variation=critic", "merl.variation_share=0.5"],
    ],
)
def test_the_critic_guided_options_run_on_forces(tmp_path, options):
    rows = metrics(train(parse_cli([*TINY, f"runs_dir={tmp_path}", "name=run", "generations=2", *options])))
    assert len(rows) == 2 and all(r["rl_fitness"] not in ("", "nan") for r in rows)


def test_peers_take_the_scenarios_continuous_actions():
    from erl_sb3.peers.benchmarl import experiment_changes, task_config

    cfg = parse_cli(["domain=vmas", "scenario.actions=continuous", "algorithm=masac"])
    validate(cfg)
    assert experiment_changes(cfg, 6000)["prefer_continuous_actions"] is True
    assert "actions" not in task_config(cfg["scenario"])
    validate(parse_cli(["domain=vmas", "scenario.actions=continuous", "algorithm=maddpg"]))
    with pytest.raises(ConfigError, match="algorithm=qmix does not take the scenario's continuous actions"):
        validate(parse_cli(["domain=vmas", "scenario.actions=continuous", "algorithm=qmix"]))
    with pytest.raises(ConfigError, match="algorithm=maddpg does not take the scenario's discrete actions"):
        validate(parse_cli(["domain=vmas", "algorithm=maddpg"]))
    with pytest.raises(ConfigError, match="algorithm=dqn is the RL-only DQN.*actions: discrete"):
        validate(parse_cli(["domain=vmas", "scenario.actions=continuous", "algorithm=dqn"]))


@pytest.mark.parametrize("algorithm", ["masac", pytest.param("mappo", marks=pytest.mark.slow)])
def test_a_continuous_peer_runs_with_benchmarls_continuous_policy(tmp_path, algorithm):
    pytest.importorskip("benchmarl")
    small = ["domain=vmas", "scenario.actions=continuous", "peer.frames_per_batch=400", "eval_episodes=4",
             "threads=1", "progress=false", "generations=1", f"runs_dir={tmp_path}", "name=run"]  # fmt: skip
    assert main([*small, f"algorithm={algorithm}"]) == 0
    (row,) = metrics(tmp_path / "run")
    assert int(row["env_steps"]) == 400 and row["eval_score"] not in ("", "nan")
    record = yaml.safe_load((tmp_path / "run" / "peer.yaml").read_text())
    assert record["experiment_changes"]["prefer_continuous_actions"] is True and record["task_changes"] == {}
