"""MultiHeadTD3 on continuous headings: shapes, heads-only training, per-agent targets and actor
gradients, the buffer's float actions, vectors, save/load (SB3's and the safe loader), the EA on
headings, MERL with it, and what is refused by name."""

import io
import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from erl_sb3.rewards import make_reward
from gymnasium import spaces

from erl_sb3 import MOPBSEnv
from erl_sb3.config import ConfigError, compose
from erl_sb3.domains import DomainError, make_domain, tag_model
from erl_sb3.domains.mopbs.homing import homing_vector
from erl_sb3.dqn import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples, MultiHeadDQN
from erl_sb3.dqn.weights import load_policy
from erl_sb3.ea import EAConfig, PopulationEvaluator
from erl_sb3.merl import MERL, MERLConfig
from erl_sb3.merl.checkpoint import CHECKPOINT, read_checkpoint
from erl_sb3.merl.distill import heading_loss
from erl_sb3.merl.variation import Variation, sample_states
from erl_sb3.td3 import MultiHeadActor, MultiHeadTD3, fused
from erl_sb3.train import parse_cli, train, validate


def headings_env(reward="l1"):
    return MOPBSEnv(scenario="headings", reward=reward)


class BoxEnv(gym.Env):
    """The spaces of a box domain (VMAS's forces): 3 agents of 4 observations and 2 actions each,
    bound 2; the written-out step's tests need only the spaces."""

    observation_space = spaces.Box(-np.inf, np.inf, (12,), np.float32)
    action_space = spaces.Box(-2.0, 2.0, (6,), np.float32)

    def reset(self, *, seed=None, options=None):
        return np.zeros(12, np.float32), {}

    def step(self, action):
        return np.zeros(12, np.float32), 0.0, False, False, {}


def box_kwargs(decentralized, pi=(8,)):
    return dict(
        policy_kwargs=dict(
            action_size=2, decentralized=decentralized, net_arch=dict(pi=list(pi), qf=[32, 32])
        )
    )


def make_model(env=None, **kw):
    args = dict(learning_starts=0, buffer_size=5000, seed=0, batch_size=32,
                policy_kwargs=dict(net_arch=dict(pi=[32, 32], qf=[32, 32])))  # fmt: skip
    args.update(kw)
    if env is None:
        env = BoxEnv() if args["policy_kwargs"].get("action_size") else headings_env()
    return MultiHeadTD3("MlpPolicy", env, **args)


def fill_random(model, n=500, seed=0):
    rng = np.random.default_rng(seed)
    obs_dim, width = model.observation_space.shape[0], model.action_space.shape[0]
    n_agents = model.actor.n_agents
    obs = rng.normal(size=(n, obs_dim)).astype(np.float32)
    model.replay_buffer.extend_batch(
        obs, rng.uniform(-1, 1, size=(n, width)).astype(np.float32), obs + 0.01,
        rng.random((n, n_agents)).astype(np.float32), rng.random((n, n_agents)) < 0.1,
        rng.random((n, n_agents)) < 0.9,
    )  # fmt: skip


def test_the_actor_heads_are_headings_whose_angle_is_the_action():
    model = make_model(policy_kwargs=dict(net_arch=dict(pi=[], qf=[16])))
    actor = model.actor
    assert isinstance(actor, MultiHeadActor) and len(actor.heads) == 8 and actor.heads[0][0].out_features == 2
    with th.no_grad():
        for head in actor.heads:
            head[0].weight.zero_()
            head[0].bias.copy_(th.tensor([-1.0, -1.0]))  # south-west: -3/4 pi
    obs = th.randn(3, model.observation_space.shape[0])
    assert th.allclose(actor(obs), th.full((3, 8), -0.75))
    angles, _ = model.predict(obs.numpy(), deterministic=True)  # SB3 unscales to the env's radians
    assert np.allclose(angles, -0.75 * math.pi, atol=1e-5)
    q = model.critic(obs, actor(obs))
    assert len(q) == 2 and q[0].shape == (3, 8)


@pytest.mark.parametrize("train_trunk", [False, True])
def test_train_moves_the_heads_and_critics_and_the_trunk_only_when_asked(train_trunk):
    model = make_model(train_trunk=train_trunk, learning_rate=1e-2)
    fill_random(model)
    trunk = [p.detach().clone() for p in model.actor.trunk.parameters()]
    heads = [p.detach().clone() for p in model.actor.heads.parameters()]
    critic = [p.detach().clone() for p in model.critic.parameters()]
    model.train(gradient_steps=4, batch_size=64)
    same = lambda before, after: all(th.equal(a, b) for a, b in zip(before, after, strict=True))  # noqa: E731
    assert not same(heads, model.actor.heads.parameters())
    assert not same(critic, model.critic.parameters())
    assert same(trunk, model.actor.trunk.parameters()) is not train_trunk
    trained = sum(p.numel() for g in model.actor.optimizer.param_groups for p in g["params"])
    assert trained == sum(p.numel() for p in (model.actor if train_trunk else model.actor.heads).parameters())
    assert model._n_updates == 4 and math.isfinite(model.last_loss)


def hand_batch(n_agents=8, obs_dim=28):
    g = th.Generator().manual_seed(0)
    obs, nxt = th.randn(5, obs_dim, generator=g), th.randn(5, obs_dim, generator=g)
    actions = th.rand(5, n_agents, generator=g) * 2 - 1
    rewards = th.rand(5, n_agents, generator=g)
    dones = (th.rand(5, n_agents, generator=g) < 0.3).float()
    alive = (th.rand(5, n_agents, generator=g) < 0.8).float()
    return MultiAgentReplayBufferSamples(obs, actions, nxt, dones, rewards, alive)


def test_targets_are_each_agents_reward_plus_the_smaller_target_critic_without_noise():
    model = make_model(gamma=0.9, target_policy_noise=0.0)
    data = hand_batch()
    with th.no_grad():
        a = model.actor_target(data.next_observations)
        q1, q2 = model.critic_target(data.next_observations, a)
    expected = data.rewards + (1 - data.dones) * 0.9 * th.minimum(q1, q2)
    assert th.allclose(model.td_targets(data), expected)
    # each agent's loss averages its own alive rows
    weights = MultiHeadDQN.td_weights(data)
    current = model.critic(data.observations, data.actions)
    direct = sum(((q - expected) ** 2 * data.alive).sum(0) / data.alive.sum(0).clamp_min(1) for q in current)
    assert th.allclose(model.critic_losses(data, weights), direct, atol=1e-6)


def test_each_actor_head_ascends_only_its_own_agents_value_in_its_own_action():
    """A critic whose agent-0 value reads only agent 1's action: head 0 then gets no gradient
    (its action does not move Q_0), head 1 none either (Q_1 is flat), as MADDPG's rule says."""
    model = make_model(policy_kwargs=dict(net_arch=dict(pi=[], qf=[])))
    with th.no_grad():
        qf = model.critic.qf0[0]  # one linear layer: (obs, cos, sin) -> 8 values
        qf.weight.zero_()
        qf.bias.zero_()
        obs_dim = model.observation_space.shape[0]
        qf.weight[0, obs_dim + 1] = 1.0  # Q_0 = cos(pi a_1)
        qf.weight[2, obs_dim + 2] = 1.0  # Q_2 = cos(pi a_2): head 2 moves
    data = hand_batch()
    model.actor.zero_grad()
    model.actor_losses(data, th.ones(5, 8)).sum().backward()
    norms = [sum(float(p.grad.abs().sum()) for p in head.parameters()) for head in model.actor.heads]
    assert norms[0] == 0.0 and norms[1] == 0.0 and norms[2] > 0.0


def _all_params(model):
    return [
        p
        for net in (model.actor, model.actor_target, model.critic, model.critic_target)
        for p in net.parameters()
    ]


@pytest.mark.parametrize(
    "kw",
    [
        dict(policy_kwargs=dict(net_arch=dict(pi=[], qf=[64, 64]))),  # the train config's networks
        dict(),  # a frozen trunk under the heads
        dict(policy_kwargs=dict(net_arch=dict(pi=[], qf=[]))),  # linear critics
        dict(loss="huber", policy_delay=1),
        dict(train_trunk=True),  # the trunk trained too
        dict(**box_kwargs(decentralized=False)),  # a box's tanh heads on a shared trunk
        dict(**box_kwargs(decentralized=True), train_trunk=True),  # VMAS's: each agent's own observation
        dict(**box_kwargs(decentralized=True, pi=())),  # a box's heads on each agent's own observation
    ],
)
def test_the_written_out_step_makes_the_autograd_steps_updates(kw):
    """Same seed, same updates: every parameter, target and Adam moment of the written-out step
    matches the autograd step's to float rounding, across two train calls (the state carries)."""
    fast, reference = make_model(learning_rate=1e-2, **kw), make_model(learning_rate=1e-2, **kw)
    fill_random(fast), fill_random(reference)
    assert fused.applies(fast)
    for call in range(2):
        th.manual_seed(call)
        fast.train(gradient_steps=7, batch_size=64)
        th.manual_seed(call)
        critic_losses, _ = reference.autograd_steps(7, 64)
    assert fast._n_updates == reference._n_updates == 14
    assert fast.last_loss == pytest.approx(float(th.stack(critic_losses).double().mean()), rel=1e-5)
    # Adam on a trained trunk grows float rounding step by step (headings: 1.5e-8 after one step,
    # 1e-5 after 8, 1e-4 after 14); the other networks stay within 1e-7.
    atol = 2e-4 if kw.get("train_trunk") else 2e-5
    for a, b in zip(_all_params(fast), _all_params(reference), strict=True):
        assert th.allclose(a, b, atol=atol), (a - b).abs().max()
    steps = {"critic": 14, "actor": 14 // reference.policy_delay}
    for optimizer in ("actor", "critic"):
        fast_opt, ref_opt = getattr(fast, optimizer).optimizer, getattr(reference, optimizer).optimizer
        for p, q in zip(fast_opt.param_groups[0]["params"], ref_opt.param_groups[0]["params"], strict=True):
            mine, theirs = fast_opt.state[p], ref_opt.state[q]
            assert float(mine["step"]) == float(theirs["step"]) == steps[optimizer]
            assert th.allclose(mine["exp_avg"], theirs["exp_avg"], atol=1e-6)
            assert th.allclose(mine["exp_avg_sq"], theirs["exp_avg_sq"], atol=1e-8)


@pytest.mark.parametrize(
    "kw",
    [dict(policy_kwargs=dict(head_arch=[8], net_arch=dict(pi=[], qf=[16]))),
     dict(policy_kwargs=dict(activation_fn=th.nn.Tanh))],
)  # fmt: skip
def test_networks_the_written_out_step_does_not_cover_train_through_autograd(kw):
    model = make_model(**kw)
    fill_random(model)
    assert not fused.applies(model)
    model.train(gradient_steps=2, batch_size=16)  # the autograd step
    assert model._n_updates == 2 and math.isfinite(model.last_loss)


def test_the_buffer_stores_headings_as_float32_and_samples_them_back():
    env = headings_env()
    buffer = MultiAgentReplayBuffer(100, env.observation_space, env.action_space, seed=0)
    assert buffer.actions.dtype == np.float32
    actions = np.linspace(-1, 1, 8 * 10, dtype=np.float32).reshape(10, 8)
    obs = np.zeros((10, 28), np.float32)
    buffer.extend_batch(obs, actions, obs, np.zeros((10, 8)), np.zeros((10, 8), bool), np.ones((10, 8), bool))
    sample = buffer.sample(4)
    assert sample.actions.dtype == th.float32 and bool(sample.actions.abs().le(1).all())
    state = buffer.state_dict()
    other = MultiAgentReplayBuffer(100, env.observation_space, env.action_space, seed=0)
    other.load_state_dict(state)
    assert np.array_equal(other.actions[:10, 0], actions)


def test_vectors_round_trip_into_the_actor_and_leave_the_critics():
    model = make_model()
    critic = [p.detach().clone() for p in model.critic.parameters()]
    vector = th.randn_like(model.parameters_to_vector())
    model.vector_to_parameters(vector)
    assert th.equal(model.parameters_to_vector(), vector)
    assert all(
        th.equal(a, b) for a, b in zip(model.actor.parameters(), model.actor_target.parameters(), strict=True)
    )
    assert all(th.equal(a, b) for a, b in zip(critic, model.critic.parameters(), strict=True))
    with pytest.raises(ValueError, match=r"parameter vector has shape \(3,\), expected"):
        model.vector_to_parameters(th.zeros(3))


def test_sb3_save_and_load_and_the_safe_loader_round_trip(tmp_path):
    model = make_model()
    tag_model(model, make_domain({"domain": "mopbs", "scenario": "headings"}))
    fill_random(model)
    model.train(3, 32)
    model.save(tmp_path / "m.zip")
    for loaded in (
        MultiHeadTD3.load(tmp_path / "m.zip", env=headings_env()),
        load_policy(tmp_path / "m.zip"),
    ):
        assert type(loaded) is MultiHeadTD3
        assert th.equal(loaded.parameters_to_vector(), model.parameters_to_vector())
        for a, b in zip(loaded.critic.parameters(), model.critic.parameters(), strict=True):
            assert th.equal(a, b)
        assert loaded.policy_delay == 2 and loaded.policy.train_trunk is False
    safe = load_policy(tmp_path / "m.zip")
    fill_random(safe)
    safe.train(2, 32)  # and it goes on training
    assert safe._n_updates == 5


def test_the_ea_acts_on_headings_with_the_angle_of_each_heading_head():
    domain = make_domain({"domain": "mopbs", "scenario": "headings"})
    model = make_model(
        env=domain.make_env(make_reward("none")), policy_kwargs=dict(net_arch=dict(pi=[], qf=[8]))
    )
    target = th.tensor(domain.scenario.tasks[0]).float().expand(8, 2) / domain.scenario.obs_scale
    vector = homing_vector(model, target)
    evaluator = PopulationEvaluator(domain, model.actor)
    ev = evaluator.evaluate(vector[None], 1, th.Generator().manual_seed(0), keep_history=True)
    start, first = ev.history[0], ev.history[1]
    step = first.pos[0] - start.pos[0]  # every agent's first move, straight at the task
    direction = th.tensor(domain.scenario.tasks[0]).float() - start.pos[0]
    assert th.allclose(step / step.norm(dim=-1, keepdim=True), direction / direction.norm(dim=-1, keepdim=True),
                       atol=1e-4)  # fmt: skip
    with pytest.raises(ValueError, match="actions are headings, and MultiHeadQNetwork acts with discrete"):
        dqn = MultiHeadDQN("MlpPolicy", MOPBSEnv(scenario="headings_moves", reward="none"))
        PopulationEvaluator(domain, dqn.q_net)


def test_merl_evolves_and_trains_multiheadtd3_and_resumes_exactly(tmp_path):
    args = ["scenario=headings", "learner=plan", "reward=l1", "ea.population_size=20", "ea.elites=2",
            "td3.gradient_steps=5", "td3.batch_size=32", "td3.critic_arch=[16]", "threads=1", "progress=false",
            "log_interval=0", "checkpoint_every=2", f"runs_dir={tmp_path}"]  # fmt: skip
    whole = train(parse_cli([*args, "generations=4", "name=whole"]))
    part = train(parse_cli([*args, "generations=2", "name=part"]))
    train(parse_cli([f"resume={part}", "generations=4", "progress=false"]))
    rows = [(whole / "metrics.csv").read_text().splitlines(), (part / "metrics.csv").read_text().splitlines()]
    drop_times = lambda line: line.split(",")[:11]  # noqa: E731 (generation .. env_steps)
    assert [drop_times(r) for r in rows[0]] == [drop_times(r) for r in rows[1]]
    assert rows[0][1].split(",")[5] == ""  # generation 0's migrant has no fate yet
    policy = load_policy(whole / "best_policy.zip")
    best = read_checkpoint(whole / CHECKPOINT)["best_vector"]
    assert type(policy) is MultiHeadTD3 and th.equal(policy.parameters_to_vector(), best)


def test_what_headings_cannot_take_is_refused_by_name():
    with pytest.raises(
        ConfigError,
        match=r"merl.rl_learner=PortfolioLearner reads a DQN's Q-values.*choose clone, persistent, distill",
    ):
        validate(compose(["scenario=headings", "merl.rl_learner=portfolio"]))
    with pytest.raises(ConfigError, match="algorithm=dqn is the RL-only DQN, for discrete actions"):
        validate(compose(["scenario=headings", "algorithm=dqn"]))
    with pytest.raises(ConfigError, match=r"td3.policy_delay=0 is invalid: expected an integer >= 1"):
        validate(compose(["scenario=headings", "td3.policy_delay=0"]))
    with pytest.raises(ValueError, match="target_noise_clip=-1 is invalid"):
        make_model(target_noise_clip=-1)
    domain_env = MOPBSEnv(scenario="headings_moves", reward="none")
    with pytest.raises(DomainError, match="need a MultiHeadTD3 \\(continuous actions\\), not a MultiHeadDQN"):
        MERL(
            MultiHeadDQN("MlpPolicy", domain_env),
            "headings",
            EAConfig(population_size=4, elites=1),
            MERLConfig(),
        )

    class DiscreteOnly(Variation):
        def vary(self, merl, children, first, second, first_fitness, second_fitness):
            return children

    with pytest.raises(
        ValueError, match="merl.variation=DiscreteOnly reads a DQN's Q-values.*merl.variation=ssne"
    ):
        MERL(make_model(), ea=EAConfig(population_size=4, elites=1), variation=DiscreteOnly)


def small_merl(**config):
    env = headings_env()
    model = make_model(env=env, policy_kwargs=dict(net_arch=dict(pi=[], qf=[16])), gradient_steps=5)
    return MERL(model, env, EAConfig(population_size=12, elites=2, init="homing"),
                MERLConfig(**config), seed=0, threads=1)  # fmt: skip


@pytest.mark.parametrize("variation", ["qfilter", "critic"])
def test_critic_guided_variation_on_headings_moves_children_towards_the_critics_actions(variation):
    merl = small_merl(variation=variation, variation_share=0.5, distill_steps=20).learn(2)
    obs, alive = sample_states(merl)
    children = merl.population[-4:]
    first, second = merl.population[:4], merl.population[4:8]
    fitness = merl.scores[:4, 0], merl.scores[4:8, 0]
    out = merl.variation.vary(merl, children, first, second, *fitness)
    assert out.shape == children.shape and not th.equal(out, children)
    if variation == "critic":  # each child now points nearer the actor's angles
        target = merl.model.greedy_actions(obs).expand(len(children), -1, -1)
        before, after = (heading_loss(heads(merl, v, obs), target, alive) for v in (children, out))
        assert bool((after < before).all())


def heads(merl, vectors, obs):
    q = merl.evaluator.q
    return q.q_values(q.layers(vectors), obs.expand(len(vectors), -1, -1))


def test_the_distill_learner_on_headings_turns_the_champion_towards_the_actor():
    merl = small_merl(rl_learner="distill", distill_steps=20).learn(2)
    champion = merl.population[0]
    migrant = merl.learner.migrate(merl, champion)
    obs, alive = sample_states(merl)
    target = merl.model.greedy_actions(obs)[None]
    before, after = (heading_loss(heads(merl, v[None], obs), target, alive) for v in (champion, migrant))
    assert float(after) < float(before)


def test_the_safe_loader_refuses_a_td3_zip_on_an_env_of_moves(tmp_path):
    model = make_model()
    buffer = io.BytesIO()
    model.save(buffer)
    with pytest.raises(ValueError, match="do not make a MultiHeadDQN on this env's spaces"):
        load_policy(buffer.getvalue(), env=MOPBSEnv(scenario="headings_moves", reward="none"))


def test_the_guide_example_trains_saves_and_loads(doc_blocks, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (block,) = doc_blocks("docs/guide/multihead_td3.md")
    scope: dict = {}
    exec(block, scope)
    assert type(scope["model"]) is MultiHeadTD3 and scope["model"]._n_updates > 0
