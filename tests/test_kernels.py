"""The numba kernels against the torch rules they replace: the same bits, boundary cases included."""

import sys

import numpy as np
import pytest
import torch
from erl_sb3.rewards import make_reward

from erl_sb3.bench import _population
from erl_sb3.domains.mopbs import MOPBSSimulator, MOPBSState, kernels, make_scenario
from erl_sb3.domains.mopbs.core import distances, nearest_other_agent
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.utils.memory import retain_freed_memory

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


def both(fn):
    """fn() with the kernels on, and with the torch rules."""
    with kernels.use(True):
        fast = fn()
    with kernels.use(False):
        plain = fn()
    return fast, plain


def assert_same(a, b):
    if isinstance(a, torch.Tensor):
        assert a.dtype == b.dtype and a.shape == b.shape and torch.equal(a, b)
    elif isinstance(a, int | float):
        assert a == b
    else:
        for x, y in zip(a, b, strict=True):
            assert_same(x, y)


def near(values):
    """Each of ``values`` in float32 with its two float32 neighbours: distances at a range's
    boundary."""
    out = []
    for v in values:
        v32 = np.float32(v)
        out += [np.nextafter(v32, np.float32(0)), v32, np.nextafter(v32, np.float32(np.inf))]
    return torch.tensor(np.array(out, dtype=np.float32))


def test_distances_are_cdists_bits_for_any_batch_shape():
    torch.manual_seed(0)
    for shape_a, shape_b in [((3, 5, 2), (3, 7, 2)), ((10, 1, 4, 2), (10, 6, 2)), ((4, 2), (9, 2)),
                             ((2, 3, 0, 2), (2, 3, 5, 2)), ((200, 64, 2), (200, 64, 2))]:  # fmt: skip
        a, b = torch.randn(shape_a) * 1e4, torch.randn(shape_b) * 1e4
        fast = distances(a, b)
        assert kernels.runs(a, b)
        assert_same(fast, torch.cdist(a, b, compute_mode="donot_use_mm_for_euclid_dist"))


def test_squared_range_is_where_the_square_root_crosses_the_range():
    rng = np.random.default_rng(0)
    for r in [*rng.uniform(1, 1e5, 200).astype(np.float32), np.float32(20000.0), np.float32(0.0)]:
        x = kernels.squared_range(float(r))
        assert np.sqrt(x) <= r and not np.sqrt(np.nextafter(x, np.float32(np.inf))) <= r
    assert kernels.squared_range(-1.0) < 0 and kernels.squared_range(float("inf")) == np.inf


def random_states(sim, b=3000, seed=0):
    """States with agents spread over several hops, some dead, some tasks done, and agents standing
    on range boundaries: of the base, of each other, of the tasks."""
    g = torch.Generator().manual_seed(seed)
    s, n, k = sim.scenario, sim.n_agents, sim.n_tasks
    state = sim.reset(b, generator=g)
    pos = (torch.rand(b, n, 2, generator=g) - 0.5) * s.comm_range * max(2, n) * 0.8
    # A third of the episodes: agents in a line along a random bearing, one comm_range apart give or
    # take one float32 step, so that the chain holds or breaks at the last bit.
    line = torch.arange(1, n + 1, dtype=torch.float64)[None, :] * s.comm_range
    line = line + torch.randint(-1, 2, (b, n), generator=g) * line * 2.0**-23
    bearing = torch.rand(b, 1, generator=g, dtype=torch.float64) * 6.283
    chain = torch.stack([line * bearing.cos(), line * bearing.sin()], -1).float() + sim.base
    pos = torch.where((torch.arange(b) % 3 == 0)[:, None, None], chain, pos)
    # Another third: agents at the task radius of a task.
    on_task = state.tasks[:, :1] + near([s.task_radius])[torch.randint(0, 3, (b, n), generator=g)][
        ..., None
    ] * torch.tensor([1.0, 0.0])
    pos = torch.where((torch.arange(b) % 3 == 1)[:, None, None], on_task, pos)
    alive = torch.rand(b, n, generator=g) < 0.85
    done = torch.rand(b, k, generator=g) < 0.3
    return MOPBSState(pos, alive, done, state.tasks, 7)


@pytest.mark.parametrize("scenario", ["paper", "paper_flags", "random", "random_nearest", "current", "scale"])
def test_a_step_and_its_observation_are_the_torch_rules_bits(scenario):
    sim = MOPBSSimulator(make_scenario(scenario))
    state = random_states(sim)
    actions = torch.randint(0, 8, state.alive.shape, generator=torch.Generator().manual_seed(1))
    assert_same(*both(lambda: sim.settle(state, state.pos)))
    assert_same(*both(lambda: sim.step(state, actions)))
    assert_same(*both(lambda: sim.observe(state)))
    per_row = state._replace(t=torch.arange(state.batch_size) % sim.horizon)  # episodes at their own times
    assert_same(*both(lambda: sim.observe(per_row)))
    done = state._replace(done_tasks=torch.ones_like(state.done_tasks))  # the nearest task is the base
    assert_same(*both(lambda: sim.observe(done)))
    assert_same(*both(lambda: nearest_other_agent(state.pos, state.alive, sim.base)))


def test_the_link_rule_follows_chains_and_breaks_them_at_the_last_bit():
    sim = MOPBSSimulator(make_scenario("paper", n_agents=3))
    r = sim.scenario.comm_range
    inside, outside = float(np.nextafter(np.float32(r), 0)), float(np.nextafter(np.float32(r), np.inf))
    pos = torch.tensor([[[r, 0.0], [2 * r, 0.0], [3 * r, 0.0]],  # three hops of exactly comm_range
                        [[r, 0.0], [r, outside], [r, 2 * r]],  # the second hop is one float32 step too long
                        [[inside, 0.0], [inside, r], [0.0, 3 * r]]])  # fmt: skip
    alive = torch.ones(3, 3, dtype=torch.bool)
    state = MOPBSState(pos, alive, torch.zeros(3, 4, dtype=torch.bool), sim.reset(3).tasks, 0)
    fast, plain = both(lambda: sim.settle(state, pos))
    assert_same(fast, plain)
    assert fast.alive.tolist() == [[True, True, True], [True, False, False], [True, True, False]]
    dead_relay = state._replace(alive=torch.tensor([[True, False, True]] * 3))  # a dead agent relays nothing
    assert both(lambda: sim.settle(dead_relay, pos))[0].alive[0].tolist() == [True, False, False]


def test_greedy_actions_are_torchs_max_ties_and_nans_included():
    q = torch.randn(500, 8)
    q[:100] = 0.0  # all tied: the first
    q[100:200, 3] = q[100:200, 5] = 1e9  # two tied maxima
    q[200:250, 6] = float("nan")  # a nan wins, as in torch
    q[250:260, 2] = q[250:260, 4] = float("nan")
    q[260:270, 0] = float("nan")
    assert_same(kernels.argmax(q.view(50, 10, 8)), q.view(50, 10, 8).max(-1).indices)


def test_moves_match_torchs_indexing_and_refuse_an_action_out_of_range():
    sim = MOPBSSimulator(make_scenario("paper"))
    state = random_states(sim, b=200)
    actions = torch.randint(-8, 8, state.alive.shape)  # negative actions count from the end in both
    assert_same(*both(lambda: sim.step(state, actions)))
    for bad in (8, -9):
        for on in (True, False):
            with kernels.use(on), pytest.raises(IndexError, match="out of bounds"):
                sim.step(state, torch.full_like(actions, bad))


@pytest.mark.parametrize("scenario", ["paper_flags", "random_nearest", "current"])
@pytest.mark.parametrize("reward", ["l1", "l2", "difference", "events"])
def test_a_collecting_evaluation_is_the_same_with_or_without_the_kernels(scenario, reward):
    sc = make_scenario(scenario)
    model, pop = _population(8, sc)
    pop[4:] = torch.randn(pop[4:].shape, generator=torch.Generator().manual_seed(0))  # these get lost
    evaluator = PopulationEvaluator(MOPBSSimulator(sc), model.q_net, make_reward(reward))

    def run():
        return evaluator.evaluate(pop, 3, torch.Generator().manual_seed(0), collect=True, epsilon=0.1)

    fast, plain = both(run)
    assert fast.env_steps < 8 * 3 * sc.horizon  # agents were lost: the live rows were picked
    assert_same(tuple(fast.transitions), tuple(plain.transitions))
    assert_same((fast.scores, fast.episode_fitness), (plain.scores, plain.episode_fitness))


def test_the_kernels_stay_out_of_autograd_and_other_dtypes():
    a = torch.randn(2, 3, 2, requires_grad=True)
    assert not kernels.runs(a) and not kernels.runs(torch.randn(2, 3, 2, dtype=torch.float64))
    distances(a, a).sum().backward()  # the torch rule, with its gradient
    assert a.grad is not None
    with kernels.use(False):
        assert not kernels.runs(torch.randn(2, 3, 2))


def test_the_environment_variable_chooses_and_a_wrong_choice_is_named():
    assert kernels.chosen(None) and kernels.chosen("numba") and not kernels.chosen("torch")
    with pytest.raises(ValueError, match="ERL_SB3_KERNELS='fast' is not one of numba, torch"):
        kernels.chosen("fast")


def test_freed_memory_is_retained_on_glibc_and_allocations_still_work():
    retained = retain_freed_memory()
    assert retained == sys.platform.startswith("linux")  # glibc here; a no-op elsewhere
    for _ in range(3):
        x = torch.ones(2**24)
        assert float(x.sum()) == 2**24
        del x
