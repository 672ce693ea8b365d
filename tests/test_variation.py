"""Critic-guided variation: the margin loss, distillation, PDERL's Q-filtered crossover, CEM-RL-style
critic steps, the distilling learner, and the offspring-improvement diagnostic."""

import dataclasses
import warnings

import pytest
import torch

from erl_sb3 import MERL, MOPBSEnv, MultiHeadDQN, make_scenario
from erl_sb3.domains.mopbs import MOPBSSimulator
from erl_sb3.ea import EAConfig, PopulationEvaluator
from erl_sb3.merl import MERLConfig, initial_population
from erl_sb3.merl.distill import DistillConfig, _linear_gradient, distill, greedy_actions, margin_loss
from erl_sb3.merl.variation import (
    CriticSteps,
    QFilteredCrossover,
    Variation,
    make_variation,
    offspring_improvement,
)


def setup(seed=0):
    torch.manual_seed(seed)
    env = MOPBSEnv(scenario=make_scenario("paper_flags", horizon=30), reward="events")
    model = MultiHeadDQN("MlpPolicy", env, policy_kwargs={"net_arch": []}, buffer_size=5000, seed=seed,
                         gradient_steps=20, batch_size=32)  # fmt: skip
    evaluator = PopulationEvaluator(MOPBSSimulator(env.scenario), model.q_net)
    return model, evaluator


def test_the_margin_loss_is_zero_once_the_target_leads_by_the_margin_at_any_scale():
    q = torch.tensor([[[[1.0, 0.0, 0.5]]]])  # (k, B, N, A): spread 1, action 0 leads action 2 by 0.5
    on = torch.ones(1, 1, dtype=torch.bool)
    zero = torch.zeros(1, 1, 1, dtype=torch.long)
    assert float(margin_loss(q, zero, on, 0.4)) == 0.0
    assert float(margin_loss(q, zero, on, 0.6)) == pytest.approx(0.1)
    assert float(margin_loss(1000 * q, zero, on, 0.6)) == pytest.approx(0.1)  # relative to the spread
    assert float(margin_loss(q, torch.ones_like(zero), on, 0.0)) == pytest.approx(1.0)  # 1 is the worst
    assert float(margin_loss(q, torch.ones_like(zero), ~on, 0.0)) == 0.0  # masked out


def test_distillation_fits_a_network_to_anothers_greedy_actions():
    model, evaluator = setup()
    student, teacher = initial_population(model, 2)
    obs = torch.randn(256, evaluator.q.net.features_dim)
    target = greedy_actions(evaluator, teacher[None], obs)
    alive = torch.ones(256, 4, dtype=torch.bool)
    before = (greedy_actions(evaluator, student[None], obs) == target).float().mean()
    fitted = distill(
        evaluator,
        student[None],
        obs,
        target,
        alive,
        DistillConfig(steps=150, lr=0.05, margin=0.05, batch=256, compile=False),
    )
    after = (greedy_actions(evaluator, fitted, obs) == target).float().mean()
    assert before < 0.3 and after > 0.9
    # A trust region: few, small steps stay close to the start.
    near = distill(
        evaluator,
        student[None],
        obs,
        target,
        alive,
        DistillConfig(steps=1, lr=0.01, margin=0.05, batch=256, compile=False),
    )
    assert float((near - student).abs().max()) <= 0.011 * float(student.pow(2).mean().sqrt())


@pytest.mark.parametrize(
    "heads",
    [
        {},
        {"dueling": True},
        {"heading": True, "dueling": True},
        {"heading": True},
        {"net_arch": [8], "dueling": True},
    ],
)
@pytest.mark.parametrize("compile", [True, False])
def test_distillation_leaves_out_the_state_value_and_moves_the_networks_as_the_full_values_would(
    heads, compile
):
    """The margin loss sees only differences between a state's action values, so distilling on
    values without the dueling state value gives the networks the full values would give; on
    linear heads with the loss's gradient written out (through torch.compile or not), with a trunk
    through autograd."""
    env = MOPBSEnv(scenario=make_scenario("paper_flags", horizon=30), reward="events")
    model = MultiHeadDQN("MlpPolicy", env, policy_kwargs={"net_arch": [], **heads}, seed=3)
    evaluator = PopulationEvaluator(MOPBSSimulator(env.scenario), model.q_net)
    start, teacher = initial_population(model, 4)[:3], initial_population(model, 1)
    obs = torch.randn(128, evaluator.q.net.features_dim)
    target = greedy_actions(evaluator, teacher, obs).expand(3, -1, -1)
    alive = torch.rand(128, 4) < 0.8
    cfg = DistillConfig(steps=20, lr=0.05, margin=0.05, batch=128, compile=compile)
    scale = start.pow(2).mean(1, keepdim=True).sqrt()
    z = torch.zeros_like(start, requires_grad=True)  # the loop on the full values, for reference
    optimizer = torch.optim.Adam([z], lr=cfg.lr)
    for _ in range(cfg.steps):
        q = evaluator.q.q_values(evaluator.q.layers(start + scale * z), obs.expand(3, -1, -1))
        optimizer.zero_grad()
        margin_loss(q, target, alive, cfg.margin).sum().backward()
        optimizer.step()
    expected = (start + scale * z).detach()
    torch.testing.assert_close(
        distill(evaluator, start, obs, target, alive, cfg), expected, rtol=1e-4, atol=1e-5
    )
    assert not torch.allclose(expected, start, atol=1e-3)  # it did move


def small_merl(variation=None, learner="persistent", archive_share=0.0, **config):
    model, _ = setup()
    env = MOPBSEnv(scenario=make_scenario("paper_flags", horizon=30), reward="events")
    merl_config = MERLConfig(rl_slot="worst", distill_steps=5, **config)
    ea = EAConfig(population_size=10, elites=2, archive_share=archive_share)
    return MERL(model, env, ea=ea, config=merl_config, learner=learner, variation=variation)


def test_q_filtered_crossover_imitates_the_parent_the_critic_prefers():
    merl = small_merl()
    merl.learn(1)  # stored states
    a, b = initial_population(merl.model, 2)[:, None]  # two unrelated parents, (1, D) each
    # A critic equal to parent b values b's greedy actions most, so every target is b's action.
    merl.model.vector_to_parameters(b[0])
    qf = QFilteredCrossover()
    obs = torch.as_tensor(merl.model.replay_buffer.observations[:256, 0])
    b_actions = greedy_actions(merl.evaluator, b, obs)
    merl.distillation = DistillConfig(steps=150, lr=0.05, margin=0.05, batch=256, compile=False)
    fa, fb = torch.ones(1), torch.zeros(1)  # a is fitter: the child starts as a
    child = qf.vary(merl, a.clone(), a, b, fa, fb)
    before = (greedy_actions(merl.evaluator, a, obs) == b_actions).float().mean()
    after = (greedy_actions(merl.evaluator, child, obs) == b_actions).float().mean()
    assert after > before + 0.3


@pytest.mark.parametrize(
    ("variation", "learner", "archive"),
    [("qfilter", "persistent", 0.0), ("critic", "distill", 0.0), ("pga", "persistent", 0.5)],
)
def test_critic_guided_runs_resume_exactly(tmp_path, variation, learner, archive):
    straight = small_merl(variation, learner, archive).learn(3)
    first = small_merl(variation, learner, archive).learn(2)
    first.save(tmp_path)
    resumed = MERL.load(tmp_path, device="cpu").learn(1)
    assert isinstance(resumed.variation, type(make_variation(variation)))
    assert torch.equal(resumed.population, straight.population)
    assert torch.equal(resumed.scores.nan_to_num(-7), straight.scores.nan_to_num(-7))
    # The variation changed the run: SSNE alone gives another population.
    assert not torch.equal(small_merl(None, learner, archive).learn(3).population, straight.population)


def test_the_pga_operator_distills_archive_elites(monkeypatch):
    """Each child it makes starts from an elite of the archive (drawn over its cells), not from
    SSNE's child or its parents; without an archive it is refused, naming the key to set."""
    import erl_sb3.merl.variation as variation

    merl = small_merl("pga", archive_share=0.5).learn(2)
    started = []
    monkeypatch.setattr(variation, "towards_critic", lambda merl, vectors: started.append(vectors) or vectors)
    children = torch.zeros(6, merl.population.shape[1])
    out = merl.variation.vary(merl, children, children, children, torch.zeros(6), torch.zeros(6))
    elites = merl.archive.state_dict()["solution"]
    assert torch.equal(out, started[0]) and out.shape == children.shape
    assert all(bool((elites == row).all(1).any()) for row in out)
    with pytest.raises(
        ValueError, match=r"draws its parents from the MAP-Elites archive: set ea.archive_share > 0"
    ):
        small_merl("pga")


def test_only_the_share_of_children_is_varied_and_only_once_the_critic_trained():
    calls = []

    class Spy(Variation):
        def vary(self, merl, children, first, second, first_fitness, second_fitness):
            calls.append((merl.model._n_updates, len(children)))
            return children

    merl = small_merl(Spy(), learner="persistent", variation_share=0.25)
    merl.learn(2)
    # 10 members: 2 elites, 8 children (the migrant replaces the worst); a quarter of 8 is 2.
    assert calls and all(n > 0 and k == 2 for n, k in calls)
    ea = EAConfig(population_size=10, elites=2)
    ea_only = MERL(
        setup()[0], make_scenario("paper_flags", horizon=30), ea=ea, reward="none", variation=Spy()
    )
    calls.clear()
    ea_only.learn(2)
    assert calls == []  # no critic: nothing to guide the children


def test_offspring_improvement_compares_every_operator_on_the_same_parents():
    merl = small_merl()
    merl.learn(2)
    merl.evaluate_population()
    rates = offspring_improvement(merl, pairs=16)
    assert set(rates) == {"mutation", "ssne", "qfilter", "critic", "critic_parent"}
    for r in rates.values():
        assert 0.0 <= r["improved"] <= r["not_worse"] <= 1.0


def test_a_bad_variation_names_the_choices():
    with pytest.raises(ValueError, match="merl.variation='pderl' is invalid: must be one of 'ssne'"):
        make_variation("pderl")
    with pytest.raises(TypeError, match="not a Variation subclass"):
        make_variation("erl_sb3.merl:MERL")
    assert make_variation("ssne") is None and isinstance(make_variation("critic"), CriticSteps)


def test_a_failing_compile_warns_once_and_runs_the_plain_function():
    from erl_sb3.utils.compiling import CompiledOrPlain

    calls = []
    both = CompiledOrPlain(lambda x: calls.append(x) or x + 1, "adding without it")

    def broken(*args):
        raise RuntimeError("no C++ compiler")

    both._compiled = broken
    with pytest.warns(
        UserWarning, match="torch.compile failed .RuntimeError: no C\\+\\+ compiler.; adding without it"
    ):
        assert both(1) == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert both(2) == 3  # plain from then on, without a second warning
    assert calls == [1, 2]


def test_a_compiled_function_compiles_every_shape_past_dynamos_recompile_limit():
    """The same shape runs the same kernels in any process: past dynamo's recompile limit (8
    shapes of one function by default) a new shape still compiles instead of running eagerly."""
    import torch._dynamo
    from torch._dynamo.utils import counters

    from erl_sb3.utils.compiling import CompiledOrPlain

    compiled = CompiledOrPlain(lambda x: (2 * x).sin(), "without it")
    before, shapes = counters["stats"]["unique_graphs"], 5
    with torch._dynamo.config.patch(recompile_limit=2):  # the limit, lowered to keep the test short
        for n in range(1, shapes + 1):
            torch.testing.assert_close(compiled(torch.ones(n)), torch.full((n,), 2.0).sin())
    assert counters["stats"]["unique_graphs"] - before == shapes


def test_distill_compile_auto_compiles_once_the_critic_has_taken_enough_td_steps(monkeypatch):
    """``merl.distill_compile=auto`` follows ``dqn.compile=auto``'s rule: eager while the critic
    has taken fewer than COMPILE_AFTER TD steps, compiled from there; true and false as set."""
    import erl_sb3.merl.distill as distill_module
    from erl_sb3.dqn.td import COMPILE_AFTER

    compiled = []
    monkeypatch.setattr(distill_module, "_compiled_gradient", lambda: compiled.append(1) or _linear_gradient)
    merl = small_merl("qfilter")
    assert merl.distillation.compile == "auto"  # MERLConfig's default
    merl.learn(1)
    children = merl.population[:2]
    runs = {}
    for setting, updates in (
        ("auto", COMPILE_AFTER - 1),
        ("auto", COMPILE_AFTER),
        (True, 0),
        (False, COMPILE_AFTER),
    ):
        merl.distillation = dataclasses.replace(merl.distillation, compile=setting)
        merl.model._n_updates = updates
        compiled.clear()
        merl.variation.vary(merl, children, children, children, torch.ones(2), torch.zeros(2))
        runs[(setting, updates)] = bool(compiled)
    assert runs == {("auto", COMPILE_AFTER - 1): False, ("auto", COMPILE_AFTER): True, (True, 0): True,
                    (False, COMPILE_AFTER): False}  # fmt: skip
