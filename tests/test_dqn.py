"""MultiHeadDQN: shapes, heads-only training, per-head TD targets, the buffer, vectors, save/load."""

import io

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure

from erl_sb3 import MOPBSEnv, MultiHeadDQN
from erl_sb3.dqn import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples, MultiHeadQNetwork


def make_model(**kw):
    args = dict(
        learning_starts=0, buffer_size=5000, seed=0, batch_size=32, policy_kwargs=dict(net_arch=[32, 32])
    )
    args.update(kw)
    return MultiHeadDQN("MlpPolicy", MOPBSEnv(reward="l2"), **args)


def fill_random(model, n=500, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 12)).astype(np.float32)
    model.replay_buffer.extend_batch(
        obs,
        rng.integers(0, 8, size=(n, 4)),
        obs + 0.01,
        rng.random((n, 4)).astype(np.float32),
        rng.random((n, 4)) < 0.1,
        rng.random((n, 4)) < 0.9,
    )


def test_shapes_and_mlppolicy_alias():
    model = make_model()
    assert isinstance(model.q_net, MultiHeadQNetwork)
    assert len(model.q_net.heads) == 4
    obs = th.randn(7, 12)
    assert model.q_net(obs).shape == (7, 4, 8)
    actions, _ = model.predict(obs.numpy(), deterministic=True)
    assert actions.shape == (7, 4)
    single, _ = model.predict(obs[0].numpy(), deterministic=True)
    assert single.shape == (4,)
    np.testing.assert_array_equal(actions, model.q_net(obs).argmax(-1).numpy())


def test_head_mlp_option():
    model = make_model(policy_kwargs=dict(net_arch=[16], head_arch=[8]))
    assert [type(m).__name__ for m in model.q_net.heads[0]] == ["Linear", "ReLU", "Linear"]
    assert model.q_net(th.randn(2, 12)).shape == (2, 4, 8)


def test_heading_heads_score_each_move_by_its_projection_on_the_heading():
    model = make_model(policy_kwargs=dict(net_arch=[], heading=True))
    head = model.q_net.heads[0]
    assert [type(m).__name__ for m in head] == ["Linear", "Heading"] and head[0].out_features == 2
    assert sum(p.numel() for p in model.q_net.parameters()) == 4 * (12 * 2 + 2)
    with th.no_grad():
        head[0].weight.zero_()
        head[0].bias.copy_(th.tensor([-1.0, -0.9]))  # heading SW, a little closer to S than to W
    q = model.q_net(th.randn(3, 12))
    assert q.shape == (3, 4, 8) and (q[:, 0].argmax(-1) == 5).all()  # action 5: SW
    with pytest.raises(TypeError, match="heading='yes' is invalid: expected true or false"):
        make_model(policy_kwargs=dict(heading="yes"))


@pytest.mark.parametrize("train_trunk", [False, True])
def test_train_trunk_switch(train_trunk):
    model = make_model(train_trunk=train_trunk, learning_rate=1e-2)
    fill_random(model)
    trunk = [p.detach().clone() for p in model.q_net.trunk.parameters()]
    heads = [p.detach().clone() for p in model.q_net.heads.parameters()]
    model.train(gradient_steps=5, batch_size=64)
    trunk_same = all(th.equal(a, b) for a, b in zip(trunk, model.q_net.trunk.parameters(), strict=True))
    heads_same = all(th.equal(a, b) for a, b in zip(heads, model.q_net.heads.parameters(), strict=True))
    assert not heads_same
    assert trunk_same is not train_trunk
    n_opt = sum(p.numel() for g in model.policy.optimizer.param_groups for p in g["params"])
    expected = model.q_net if train_trunk else model.q_net.heads
    assert n_opt == sum(p.numel() for p in expected.parameters())


def hand_batch():
    obs = th.tensor([[0.1] * 12, [0.2] * 12, [0.3] * 12])
    nxt = th.tensor([[0.4] * 12, [0.5] * 12, [0.6] * 12])
    actions = th.tensor([[0, 1, 2, 3], [4, 5, 6, 7], [7, 7, 7, 7]])
    rewards = th.tensor([[1.0, 0.0, 0.5, 2.0], [0.0, 1.0, 1.0, 1.0], [3.0, 3.0, 3.0, 3.0]])
    dones = th.tensor([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    alive = th.tensor([[1.0, 1.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], [1.0, 1.0, 1.0, 0.0]])
    return MultiAgentReplayBufferSamples(obs, actions, nxt, dones, rewards, alive)


def test_td_targets_and_head_losses_equal_a_direct_computation():
    model = make_model(gamma=0.9)
    with th.no_grad():
        model.q_net_target.heads[1][0].bias.add_(1.0)  # target differs from the online net
    data = hand_batch()
    target = model.td_targets(data)
    losses = model.head_losses(data)
    for i in range(4):
        rows, total = 0, 0.0
        for b in range(3):
            q_next = model.q_net_target(data.next_observations[b : b + 1])[0, i].max()
            y = data.rewards[b, i] + 0.9 * (1 - data.dones[b, i]) * q_next
            assert target[b, i].item() == pytest.approx(y.item(), abs=1e-6)
            if data.alive[b, i]:
                q = model.q_net(data.observations[b : b + 1])[0, i, data.actions[b, i]]
                total += (q - y).item() ** 2
                rows += 1
        assert losses[i].item() == pytest.approx(total / max(rows, 1), abs=1e-5)


def test_dead_agent_transitions_contribute_nothing_to_its_head():
    model = make_model()
    data = hand_batch()
    changed = data._replace(rewards=data.rewards.clone())
    changed.rewards[:, 3] = 1000.0  # agent 3 is dead in every row
    changed.rewards[1, 1] = -50.0  # agent 1 is dead in row 1
    assert th.allclose(model.head_losses(data), model.head_losses(changed))
    model.policy.optimizer.zero_grad()
    model.head_losses(changed).sum().backward()
    assert all(p.grad is None or not p.grad.any() for p in model.q_net.heads[3].parameters())
    assert any(p.grad.abs().sum() > 0 for p in model.q_net.heads[0].parameters())


@pytest.mark.parametrize(
    ("shape", "dtype"), [((3, 1, 4), np.float32), ((2**19, 1, 8), np.float32), ((2**22, 1, 4), bool)]
)
def test_the_buffers_arrays_are_zeros_that_write_and_pickle_as_numpys(shape, dtype):
    """lazy_zeros (large arrays mapped without NumPy's huge-page advice) is np.zeros to a reader."""
    import pickle

    from erl_sb3.dqn.buffers import lazy_zeros

    a = lazy_zeros(shape, dtype)
    assert a.shape == shape and a.dtype == dtype and a.flags.writeable and not a.any()
    a[-1] = 1
    back = pickle.loads(pickle.dumps(a))
    assert back.sum() == a.sum() == np.prod(shape[1:]) and th.from_numpy(a).sum() == a.sum()


def test_buffer_wrap_around_keeps_the_newest():
    env = MOPBSEnv()
    buf = MultiAgentReplayBuffer(10, env.observation_space, env.action_space, device="cpu", seed=0)

    def batch(start, n):
        idx = np.arange(start, start + n, dtype=np.float32)
        obs = np.repeat(idx[:, None], 12, 1)
        return (
            obs,
            np.zeros((n, 4), int),
            obs + 0.5,
            np.repeat(idx[:, None], 4, 1),
            np.zeros((n, 4), bool),
            np.ones((n, 4), bool),
        )

    buf.extend_batch(*batch(0, 7))
    assert buf.pos == 7 and not buf.full
    buf.extend_batch(*batch(7, 6))  # 13 written: wraps by 3
    assert buf.pos == 3 and buf.full
    assert sorted(buf.observations[:, 0, 0].tolist()) == list(range(3, 13))
    buf.extend_batch(*batch(13, 25))  # more than the capacity: only the newest 10 stay
    assert sorted(buf.observations[:, 0, 0].tolist()) == list(range(28, 38))
    assert buf.observations[(buf.pos - 1) % 10, 0, 0] == 37  # the newest sits just before pos
    sample = buf.sample(64)
    assert set(sample.observations[:, 0].tolist()) <= set(range(28, 38))
    np.testing.assert_array_equal(sample.rewards[:, 0].numpy(), sample.observations[:, 0].numpy())


def test_buffer_add_from_sb3_rollouts_uses_per_agent_info():
    env = MOPBSEnv()
    buf = MultiAgentReplayBuffer(10, env.observation_space, env.action_space, device="cpu")
    info = {"agent_rewards": np.array([1, 2, 3, 4], np.float32), "alive": np.array([1, 1, 0, 1], bool),
            "prev_alive": np.array([1, 0, 1, 1], bool), "TimeLimit.truncated": True}  # fmt: skip
    obs = np.ones((1, 12), np.float32)
    buf.add(obs, obs, np.array([[1, 2, 3, 4]]), np.array([4.0]), np.array([True]), [info])
    np.testing.assert_array_equal(buf.rewards[0, 0], [1, 2, 3, 4])
    np.testing.assert_array_equal(buf.alive[0, 0], [1, 0, 1, 1])
    # The time-out is not a done, but agent 2's death is.
    np.testing.assert_array_equal(buf.dones[0, 0], [0, 0, 1, 0])


def test_parameter_vector_round_trip_resyncs_target_and_resets_optimizer():
    model = make_model()
    fill_random(model)
    model.train(3, 32)
    assert len(model.policy.optimizer.state) > 0
    vec = model.parameters_to_vector()
    assert vec.shape == (sum(p.numel() for p in model.q_net.parameters()),)
    new = th.randn_like(vec)
    model.vector_to_parameters(new)
    assert th.equal(model.parameters_to_vector(), new)
    target = th.nn.utils.parameters_to_vector(model.q_net_target.parameters())
    assert th.equal(target, new)
    assert len(model.policy.optimizer.state) == 0
    with pytest.raises(ValueError, match="expected"):
        model.vector_to_parameters(new[:-1])


def test_training_a_loaded_vector_leaves_the_callers_tensor_alone():
    # MERL loads the champion's row of the population; training the copy must not rewrite it.
    model = make_model(learning_rate=1e-2)
    fill_random(model)
    population = th.randn(3, model.parameters_to_vector().numel())
    before = population.clone()
    model.vector_to_parameters(population[1])
    model.train(5, 32)
    assert not th.equal(model.parameters_to_vector(), before[1])
    assert th.equal(population, before)


def test_target_update_counts_gradient_steps():
    model = make_model(target_update_interval=4, learning_rate=1e-2)
    fill_random(model)
    before = th.nn.utils.parameters_to_vector(model.q_net_target.parameters()).clone()
    model.train(3, 32)
    assert th.equal(th.nn.utils.parameters_to_vector(model.q_net_target.parameters()), before)
    model.train(1, 32)
    assert th.equal(
        th.nn.utils.parameters_to_vector(model.q_net_target.parameters()), model.parameters_to_vector()
    )


def test_learn_on_the_env_runs_and_logs(tmp_path):
    model = make_model(learning_starts=200, train_freq=4, target_update_interval=100)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(2500, log_interval=1)
    assert model.num_timesteps == 2500 and model._n_updates > 500
    header = (tmp_path / "progress.csv").read_text().splitlines()[0]
    assert "train/loss" in header and "rollout/ep_rew_mean" in header


def test_rejects_a_discrete_action_space():
    import gymnasium as gym

    with pytest.raises((AssertionError, ValueError), match="MultiDiscrete"):
        MultiHeadDQN("MlpPolicy", gym.make("CartPole-v1"))


@pytest.mark.parametrize("heading", [False, True])
def test_save_load_keeps_predictions_and_goes_on_training(tmp_path, heading):
    model = make_model(loss="huber", policy_kwargs=dict(net_arch=[32, 32], heading=heading))
    model.learn(600)
    model.save(tmp_path / "m.zip")
    model.save_replay_buffer(tmp_path / "rb.pkl")
    obs = np.random.default_rng(0).normal(size=(16, 12)).astype(np.float32)
    loaded = MultiHeadDQN.load(tmp_path / "m.zip")  # no env needed
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )
    assert loaded.loss == "huber" and not loaded.train_trunk and loaded.q_net.heading is heading
    resumed = MultiHeadDQN.load(tmp_path / "m.zip", env=MOPBSEnv(reward="l2"))
    resumed.load_replay_buffer(tmp_path / "rb.pkl")
    assert resumed.replay_buffer.pos == model.replay_buffer.pos
    np.testing.assert_array_equal(resumed.replay_buffer.rewards, model.replay_buffer.rewards)
    resumed.learn(200, reset_num_timesteps=False)
    assert resumed.num_timesteps == 800


def test_train_trunk_is_honoured_in_policy_kwargs():
    model = make_model(policy_kwargs=dict(net_arch=[16], train_trunk=True))
    assert model.train_trunk and model.policy.train_trunk
    assert not make_model().train_trunk  # the default: heads only (MERL's learner)
    with pytest.raises(ValueError, match="disagree"):
        make_model(train_trunk=False, policy_kwargs=dict(train_trunk=True))


def test_the_readme_dqn_example_is_the_rl_only_baseline(doc_blocks):
    from erl_sb3.rewards import make_reward

    from erl_sb3.config import compose
    from erl_sb3.domains import make_domain
    from erl_sb3.rl_only import make_dqn

    (example,) = doc_blocks("docs/guide/multihead_dqn.md")
    namespace = {}
    exec(compile(example.split("model.learn")[0], "multihead_dqn.md", "exec"), namespace)
    ours = namespace["model"]
    cfg = compose(
        ["algorithm=dqn", "reward=l2", "scenario=paper", "dqn.net_arch=[64,64]", "dqn.heading=false"]
    )
    theirs = make_dqn(cfg, make_domain("paper"), make_reward("l2"), "cpu")
    keys = ["learning_rate", "gamma", "batch_size", "buffer_size", "learning_starts", "train_freq",
            "gradient_steps", "target_update_interval", "max_grad_norm", "exploration_fraction",
            "exploration_final_eps", "exploration_initial_eps", "train_trunk", "loss", "tau"]  # fmt: skip
    assert {k: getattr(ours, k) for k in keys} == {k: getattr(theirs, k) for k in keys}
    assert str(ours.q_net) == str(theirs.q_net)  # the same trunk and heads
    assert ours.observation_space == theirs.observation_space


def test_double_q_targets_value_the_online_greedy_action_with_the_target_network():
    model = make_model(double_q=True)
    fill_random(model)
    with th.no_grad():  # make the two networks disagree
        for p in model.q_net_target.parameters():
            p.add_(th.randn_like(p))
    data = model.replay_buffer.sample(64)
    online = model.q_net(data.next_observations).argmax(-1, keepdim=True)
    expected = model.q_net_target(data.next_observations).gather(-1, online).squeeze(-1)
    th.testing.assert_close(model.td_targets(data), data.rewards + (1 - data.dones) * model.gamma * expected)
    plain = make_model()
    plain.q_net.load_state_dict(model.q_net.state_dict())
    plain.q_net_target.load_state_dict(model.q_net_target.state_dict())
    assert not th.allclose(plain.td_targets(data), model.td_targets(data))  # max over the target's own
    saved = io.BytesIO()
    model.save(saved)
    saved.seek(0)
    assert MultiHeadDQN.load(saved).double_q  # saved with the model


@pytest.mark.parametrize("heading", [False, True])
def test_dueling_heads_add_a_state_value_that_leaves_the_greedy_action_alone(heading):
    model = make_model(policy_kwargs=dict(net_arch=[], heading=heading, dueling=True))
    head = model.q_net.heads[0]
    assert [type(m).__name__ for m in head] == ["Linear", "Heading" if heading else "Dueling"]
    assert head[0].out_features == (3 if heading else 9)
    obs = th.randn(5, 12)
    raw = head[0](obs)  # (5, out): the advantages (or heading), then V
    q = model.q_net(obs)[:, 0]
    v = raw[:, -1:]
    # The state value is the mean action value: what TD targets of one sign need (and what a
    # heading alone cannot hold: its 8 projections sum to 0).
    th.testing.assert_close(q.mean(-1, keepdim=True), v)
    without_v = raw.clone()
    without_v[:, -1] = 0
    th.testing.assert_close(q - v, head[1](without_v))
    assert th.equal(q.argmax(-1), head[1](without_v).argmax(-1))
    if not heading:
        th.testing.assert_close(q, v + raw[:, :-1] - raw[:, :-1].mean(-1, keepdim=True))


def test_dueling_saves_and_loads(tmp_path):
    model = make_model(policy_kwargs=dict(net_arch=[], heading=True, dueling=True))
    model.save(tmp_path / "m.zip")
    loaded = MultiHeadDQN.load(tmp_path / "m.zip")
    assert loaded.q_net.dueling and loaded.q_net.heads[0][1].value
    obs = th.randn(4, 12)
    th.testing.assert_close(loaded.q_net(obs), model.q_net(obs))


def test_replay_ratio_turns_new_transitions_into_gradient_steps():
    assert make_model(gradient_steps=7).steps_for(1000) == 7  # no ratio: the fixed count
    model = make_model(gradient_steps=7, replay_ratio=0.25)
    assert model.steps_for(1000) == 250 and model.steps_for(2) == 0
    for bad in (0, -1.0, float("nan"), "1"):
        with pytest.raises(ValueError, match=r"replay_ratio=.* is invalid: expected None or a number > 0"):
            make_model(replay_ratio=bad)


def reference_train(model, gradient_steps, batch_size):
    """MultiHeadDQN.train as it was before the fused step: one sampled batch, three module forward
    passes, a per-parameter optimizer step and SB3's Polyak update at a time."""
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.utils import polyak_update

    if getattr(model, "_logger", None) is None:
        model.set_logger(Logger(folder=None, output_formats=[]))
    model._update_learning_rate(model.policy.optimizer)
    params = list(model.policy.parameters() if model.train_trunk else model.q_net.heads.parameters())
    losses = []
    for _ in range(gradient_steps):
        loss = model.head_losses(model.replay_buffer.sample(batch_size)).sum()
        losses.append(loss.item())
        model.policy.optimizer.zero_grad()
        loss.backward()
        th.nn.utils.clip_grad_norm_(params, model.max_grad_norm)
        model.policy.optimizer.step()
        model._n_updates += 1
        if model._n_updates % model.target_update_interval == 0:
            polyak_update(model.q_net.parameters(), model.q_net_target.parameters(), model.tau)
    return float(np.mean(losses))


HEADS = {
    "plain": dict(net_arch=[]),
    "dueling": dict(net_arch=[], dueling=True),
    "heading": dict(net_arch=[], heading=True, dueling=True),
    "mlp_trunk_and_heads": dict(net_arch=[16], head_arch=[8]),
    "trunk_and_linear_heads": dict(net_arch=[16], dueling=True),
}


@pytest.mark.parametrize("heads", sorted(HEADS))
@pytest.mark.parametrize(("double_q", "train_trunk"), [(False, False), (True, False), (True, True)])
def test_the_fused_train_step_equals_the_step_at_a_time(heads, double_q, train_trunk):
    """Same batches, same updates: parameters, target network, optimizer state and loss agree to
    float tolerance after 30 steps, with soft target updates, double-DQN targets and clipping."""
    kw = dict(policy_kwargs=HEADS[heads], double_q=double_q, train_trunk=train_trunk, tau=0.1,
              target_update_interval=3, learning_rate=3e-3, max_grad_norm=0.5)  # fmt: skip
    fused, stepwise = make_model(**kw), make_model(**kw)
    for model in (fused, stepwise):
        fill_random(model)
        reference_train(model, 2, 32)  # optimizer state for the fused step to read in
    fused.train(30, 32)
    expected_loss = reference_train(stepwise, 30, 32)
    assert fused._n_updates == stepwise._n_updates == 32
    assert fused.last_loss == pytest.approx(expected_loss, rel=1e-5)
    for net in ("q_net", "q_net_target"):
        for a, b in zip(getattr(fused, net).parameters(), getattr(stepwise, net).parameters(), strict=True):
            th.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    states = fused.policy.optimizer.state, stepwise.policy.optimizer.state
    params = [p for g in fused.policy.optimizer.param_groups for p in g["params"]]
    others = [p for g in stepwise.policy.optimizer.param_groups for p in g["params"]]
    for p, q in zip(params, others, strict=True):
        assert states[0][p].keys() == states[1][q].keys()
        for key in states[0][p]:
            th.testing.assert_close(states[0][p][key], states[1][q][key], rtol=1e-5, atol=1e-7)


def fill_with_returns(model, n=500, seed=0):
    """fill_random, with a known return on every row but a few (nan, as for SB3's own rollouts)."""
    fill_random(model, n, seed)
    returns = np.random.default_rng(seed + 1).normal(size=(n, 1, 4)).astype(np.float32)
    returns[:50, :, 1] = np.nan
    model.replay_buffer.returns[:n] = returns


@pytest.mark.parametrize("double_q", [False, True])
def test_a_stack_of_critics_trains_each_as_its_own_td_step(double_q):
    """StackedTD on K critics with their own discounts gives, critic for critic, what K separate
    DQNs of those discounts give on the same batches (each clipped by its own gradient norm)."""
    from erl_sb3.dqn.td import StackedTD

    kw = dict(policy_kwargs=HEADS["dueling"], double_q=double_q, tau=0.1, target_update_interval=3,
              learning_rate=3e-3, max_grad_norm=0.5)  # fmt: skip
    stacked, *alone = make_model(**kw), make_model(gamma=0.9, **kw), make_model(gamma=0.99, **kw)
    for model in (stacked, *alone):
        fill_random(model)
    start = stacked.parameters_to_vector()
    td = StackedTD(stacked, start.expand(2, -1), start.expand(2, -1),
                   th.tensor([0.9, 0.99]), th.tensor([False, False]))  # fmt: skip
    td.train(10, 32)
    online, target, state = td.result()
    td = StackedTD(stacked, online, target, th.tensor([0.9, 0.99]), th.tensor([False, False]), state)
    td.train(10, 32)  # and goes on from its saved optimizer state
    online, target, _ = td.result()
    for k, model in enumerate(alone):
        model.train(10, 32)
        model.train(10, 32)
        th.testing.assert_close(online[k], model.parameters_to_vector(), rtol=1e-5, atol=1e-6)
        th.testing.assert_close(
            target[k], th.nn.utils.parameters_to_vector(model.q_net_target.parameters()), rtol=1e-5, atol=1e-6
        )


def test_a_monte_carlo_critic_regresses_on_the_stored_returns():
    """Its loss is each head's squared error against the row's return, over rows whose agent was
    alive and whose return is known; bootstrapped critics beside it are unchanged by it."""
    from erl_sb3.dqn.td import StackedTD

    model = make_model(gamma=0.9, policy_kwargs=HEADS["dueling"])
    fill_with_returns(model)
    rng = dict(model.replay_buffer.rng.bit_generator.state)
    start = model.parameters_to_vector().expand(2, -1)
    td = StackedTD(model, start, start, th.tensor([0.9, 1.0]), th.tensor([False, True]))
    loss = td.train(1, 64)[0]
    model.replay_buffer.rng.bit_generator.state = rng
    data = model.replay_buffer.sample(64)
    with th.no_grad():
        q = model.q_net(data.observations).gather(-1, data.actions.unsqueeze(-1)).squeeze(-1)
        known = data.alive * data.returns.isfinite()
        mc = ((q - data.returns.nan_to_num()) ** 2 * known).sum(0) / known.sum(0)
        td_loss = model.head_losses(data)
    assert bool(data.returns.isnan().any()) and bool(known.sum(0).all())
    assert float(loss) == pytest.approx(float(mc.sum() + td_loss.sum()), rel=1e-5)


def assert_same_training(td, losses, reference, expected):
    """Two StackedTD runs agree to float rounding: losses, parameters, targets, optimizer state."""
    th.testing.assert_close(th.stack(losses), th.stack(expected), rtol=1e-5, atol=1e-6)
    (online, target, state), (online_ref, target_ref, state_ref) = td.result(), reference.result()
    th.testing.assert_close(online, online_ref, rtol=1e-5, atol=1e-6)
    th.testing.assert_close(target, target_ref, rtol=1e-5, atol=1e-6)
    assert state.keys() == state_ref.keys()
    for key in state:
        th.testing.assert_close(state[key], state_ref[key], rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("heads", ["plain", "dueling", "heading", "trunk_and_linear_heads"])
@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_the_written_out_step_of_linear_heads_is_autograds(heads, loss):
    """On linear heads the TD step's gradient is written out instead of recorded: it gives what
    autograd's step gives, with a bootstrapped and a Monte-Carlo critic, double-DQN targets from a
    target network that differs from the online one, clipping and soft updates."""
    from erl_sb3.dqn.td import StackedTD

    model = make_model(policy_kwargs=HEADS[heads], loss=loss, double_q=True, tau=0.1, target_update_interval=2,
                       learning_rate=3e-3, max_grad_norm=0.5)  # fmt: skip
    fill_with_returns(model)
    start = model.parameters_to_vector()
    target = start + 0.1 * th.randn(start.shape, generator=th.Generator().manual_seed(0))
    args = (start.expand(2, -1), target.expand(2, -1), th.tensor([0.9, 1.0]), th.tensor([False, True]))
    rng = dict(model.replay_buffer.rng.bit_generator.state)
    written = StackedTD(model, *args)
    losses = written.train(20, 32)
    model.replay_buffer.rng.bit_generator.state, model._n_updates = rng, 0
    recorded = StackedTD(model, *args, autograd=True)
    expected = recorded.train(20, 32)
    assert written.linear and not recorded.linear
    assert_same_training(written, losses, recorded, expected)


@pytest.mark.parametrize("heads", ["dueling", "heading", "trunk_and_linear_heads"])
def test_the_compiled_blocks_take_the_eager_steps(heads):
    """compile=True runs whole blocks of the written-out step through torch.compile, Adam written
    out, and the rest eagerly: 21 steps (two blocks and five eager steps) give the eager steps'
    losses, parameters, targets and Adam state to float rounding, with a bootstrapped and a
    Monte-Carlo critic, double-DQN targets, weight decay and Polyak updates every third step."""
    from erl_sb3.dqn.td import BLOCK, StackedTD

    kw = dict(policy_kwargs={**HEADS[heads], "optimizer_kwargs": {"weight_decay": 0.01}}, double_q=True,
              tau=0.1, target_update_interval=3, learning_rate=3e-3, max_grad_norm=0.5)  # fmt: skip
    model = make_model(**kw)
    fill_with_returns(model)
    start = model.parameters_to_vector()
    target = start + 0.1 * th.randn(start.shape, generator=th.Generator().manual_seed(0))
    args = (start.expand(2, -1), target.expand(2, -1), th.tensor([0.9, 1.0]), th.tensor([False, True]))
    rng = dict(model.replay_buffer.rng.bit_generator.state)
    steps = 2 * BLOCK + 5
    compiled = StackedTD(model, *args, compile=True)
    losses = compiled.train(steps, 32)
    assert compiled.block is not None and compiled.block._compiled is not None  # it did compile
    model.replay_buffer.rng.bit_generator.state, model._n_updates = rng, 0
    eager = StackedTD(model, *args, compile=False)
    expected = eager.train(steps, 32)
    assert eager.block is None and model._n_updates == steps
    assert_same_training(compiled, losses, eager, expected)


def test_compile_auto_compiles_once_the_model_has_taken_enough_steps():
    from erl_sb3.dqn.td import COMPILE_AFTER, FlatTD

    model = make_model(policy_kwargs=HEADS["dueling"], compile="auto")
    assert FlatTD(model).block is None  # a fresh model: not worth compiling yet
    model._n_updates = COMPILE_AFTER
    assert FlatTD(model).block is not None
    model.compile = False
    assert FlatTD(model).block is None
    mlp = make_model(policy_kwargs=HEADS["mlp_trunk_and_heads"], compile=True)
    assert FlatTD(mlp).block is None  # the autograd step: nothing to compile
    with pytest.raises(ValueError, match="compile='yes' is invalid: expected True, False or 'auto'"):
        make_model(compile="yes")


def test_the_buffer_keeps_returns_and_loads_a_checkpoint_made_without_them():
    model = make_model()
    fill_with_returns(model, n=40)
    state = model.replay_buffer.state_dict()
    np.testing.assert_array_equal(state["rows"]["returns"].numpy(), model.replay_buffer.returns[:40])
    del state["rows"]["returns"]  # as saved before the buffer kept returns
    other = make_model()
    other.replay_buffer.load_state_dict(state)
    assert np.isnan(other.replay_buffer.returns[:40]).all()
    np.testing.assert_array_equal(other.replay_buffer.rewards[:40], model.replay_buffer.rewards[:40])
