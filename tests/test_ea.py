"""EA operators and batched population evaluation."""

import dataclasses
import math

import pytest
import torch
from erl_sb3.rewards import make_reward

from erl_sb3 import MOPBSEnv, MultiHeadDQN
from erl_sb3.domains.mopbs import MOPBSSimulator, MOPBSState, make_scenario
from erl_sb3.domains.mopbs.homing import homing_vector
from erl_sb3.ea import (
    EAConfig,
    PopulationEvaluator,
    crossover,
    mutate,
    next_generation,
    row_ids,
    selection_fitness,
    tournament_select,
)
from erl_sb3.merl import MERLConfig, initial_population


def gen(seed=0):
    return torch.Generator().manual_seed(seed)


@pytest.mark.parametrize(("size", "k"), [(1, 4), (2, 4), (3, 5)])
def test_tournament_prefers_the_fitter_with_the_expected_probability(size, k):
    fitness = torch.arange(k, dtype=torch.float32)  # member r has rank r + 1 from the worst
    n = 40000
    winners = tournament_select(fitness, n, size, gen())
    freq = torch.bincount(winners, minlength=k).float() / n
    expected = torch.tensor([((r + 1) ** size - r**size) / k**size for r in range(k)])
    assert torch.allclose(freq, expected, atol=0.01)


def small_net():
    return MultiHeadDQN("MlpPolicy", MOPBSEnv(), buffer_size=100, policy_kwargs={"net_arch": [8]}).q_net


def test_row_ids_cover_matrix_rows_and_bias_entries():
    net = small_net()
    ids = row_ids(net)
    assert ids.shape == (sum(p.numel() for p in net.parameters()),)
    # trunk: 8 rows of 12 weights, 8 bias entries; 4 heads: 8 rows of 8 weights and 8 bias entries each
    assert int(ids.max()) + 1 == 8 + 8 + 4 * (8 + 8)
    assert torch.bincount(ids)[:8].tolist() == [12] * 8


def test_crossover_children_take_each_row_from_one_parent():
    net = small_net()
    ids = row_ids(net)
    d = ids.numel()
    a, b = torch.zeros(50, d), torch.ones(50, d)
    child = crossover(a, b, ids, gen())
    for r in range(int(ids.max()) + 1):
        values = child[:, ids == r]
        assert ((values == 0).all(1) | (values == 1).all(1)).all()
    share = child.mean().item()
    assert 0.4 < share < 0.6  # rows come from either parent with probability 1/2


def test_head_crossover_takes_each_agents_whole_head_from_one_parent():
    net = small_net()
    ids = row_ids(net, "heads")
    names = [name for name, p in net.named_parameters() for _ in range(p.numel())]
    # trunk: 8 rows and 8 bias entries as before; then one unit per head
    assert int(ids.max()) + 1 == 8 + 8 + 4
    for h in range(4):
        in_head = torch.tensor([n.startswith(f"heads.{h}.") for n in names])
        assert ids[in_head].unique().numel() == 1
        assert not (ids[~in_head] == ids[in_head][0]).any()
    d = ids.numel()
    child = crossover(torch.zeros(200, d), torch.ones(200, d), ids, gen())
    for h in range(4):
        head = child[:, torch.tensor([n.startswith(f"heads.{h}.") for n in names])]
        assert ((head == 0).all(1) | (head == 1).all(1)).all()
        assert 0.3 < head[:, 0].mean().item() < 0.7


def test_homing_start_plays_random_plans_within_the_tasks_reach():
    """ea.init=homing: every initial member's agents walk to their own random points, all within
    the farthest task's distance of the base, and then stay near them."""
    from erl_sb3.domains.mopbs.homing import random_homing

    scenario = make_scenario("scale")
    env = MOPBSEnv(scenario=scenario)
    model = MultiHeadDQN("MlpPolicy", env, buffer_size=100, policy_kwargs={"net_arch": [], "heading": True})
    reach = scenario.task_reach / scenario.obs_scale
    assert scenario.task_reach == pytest.approx(30000.0, rel=1e-6)
    pop = random_homing(model, 32, reach, gen())
    with pytest.warns(UserWarning, match="no relay is needed"):
        far = dataclasses.replace(scenario, comm_range=1e9)  # nobody is lost: the walk is seen whole
    ev = PopulationEvaluator(MOPBSSimulator(far), model.q_net).evaluate(pop, 1, gen(), keep_history=True)
    final = ev.final.pos / scenario.obs_scale  # (32, N, 2), base at the origin
    assert (final.norm(dim=-1) <= reach + 2 * scenario.speed / scenario.obs_scale).all()
    assert final.norm(dim=-1).std() > 0.1 * reach  # points spread over the disc, not one plan
    halfway = ev.history[60].pos / scenario.obs_scale
    assert (final - halfway).norm(dim=-1).max() <= 2 * scenario.speed / scenario.obs_scale  # they stay


def test_mutation_touches_about_the_configured_fraction():
    pop = torch.randn(40, 2000)
    for frac in (0.05, 0.2):
        cfg = EAConfig(mutation_prob=1.0, mutation_frac=frac)
        changed = (mutate(pop, cfg, gen()) != pop).float().mean().item()
        assert changed == pytest.approx(frac, abs=0.01)
    cfg = EAConfig(mutation_prob=0.5, mutation_frac=0.1)
    per_member = (mutate(pop, cfg, gen(1)) != pop).any(1).float().mean().item()
    assert per_member == pytest.approx(0.5, abs=0.2)
    # Gaussian mutation is scaled by |w|: a zero weight only changes by reset.
    zeros = torch.zeros(10, 1000)
    out = mutate(zeros, EAConfig(mutation_prob=1.0, mutation_frac=1.0, reset_prob=0.0), gen())
    assert (out == 0).all()


def test_elites_survive_unchanged_and_children_fill_the_rest():
    cfg = EAConfig(population_size=6, elites=2)
    pop = torch.randn(6, 30)
    scores = torch.tensor([[1.0], [5.0], [3.0], [0.0], [5.0], [2.0]])
    ids = torch.arange(30)
    rl = torch.full((30,), 7.0)
    new, new_scores, fate, at = next_generation(pop, scores, rl, torch.tensor([4.0]), cfg, ids, gen())
    assert fate == "" and at == 2  # nothing judged yet; the migrant sits after the elites
    assert new.shape == (6, 30)
    assert torch.equal(new[0], pop[1]) and torch.equal(new[1], pop[4])  # ties: lower index first
    assert torch.equal(new[2], rl) and new_scores[2].item() == 4.0
    assert new_scores[:2, 0].tolist() == [5.0, 5.0] and new_scores[3:].isnan().all()
    worst = dict(rl_slot="worst")
    new, new_scores, fate, at = next_generation(
        pop, scores, rl, torch.tensor([9.0]), cfg, ids, gen(), **worst
    )
    assert torch.equal(new[0], rl)  # it replaced member 3 and is now the best elite
    assert new_scores[2:].isnan().all()
    assert fate == "elite" and at is None  # judged in the same selection


def test_a_migrants_fate_is_elite_selected_or_discarded():
    pop, ids = torch.randn(6, 30), torch.arange(30)
    g = torch.tensor([[5.0], [1.0], [2.0], [3.0], [0.0], [4.0]])

    def fate(judge, scores=g, tournament=2):
        c = EAConfig(population_size=6, elites=1, tournament_size=tournament)
        return next_generation(pop, scores, None, None, c, ids, gen(), judge=judge).fate

    assert fate(0) == "elite"
    assert fate(4, tournament=6) == "discarded"  # the worst never wins a tournament of everyone
    assert fate(5, tournament=6) == "selected"  # the second best wins every tournament the best is not in


def test_ea_config_errors_name_the_value():
    with pytest.raises(ValueError, match=r"ea.elites=10 is invalid: must be in \[0, population_size=10\)"):
        EAConfig(elites=10)
    with pytest.raises(ValueError, match="merl.rl_slot='best'"):
        MERLConfig(rl_slot="best")
    with pytest.raises(TypeError, match="rl_slot"):
        EAConfig(rl_slot="worst")  # a MERL setting, not the EA's


def rollout_alone(model, vector, scenario, reward):
    env = MOPBSEnv(scenario=scenario, reward=reward)
    model.vector_to_parameters(vector)
    obs, _ = env.reset(seed=0)
    steps = 0
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, term, trunc, info = env.step(action)
        steps += 1
        if term or trunc:
            return info["global_reward"], steps


@pytest.mark.parametrize(
    ("scenario", "net"),
    [
        ("paper", {}),
        ("current", {}),
        ("paper", {"net_arch": [], "heading": True}),
        ("paper", {"heading": True}),
        ("paper", {"net_arch": [], "dueling": True}),
        ("paper", {"heading": True, "dueling": True}),
    ],
)
def test_batched_evaluation_gives_every_policy_its_gym_env_score(scenario, net):
    torch.manual_seed(0)
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(scenario=scenario), buffer_size=100, policy_kwargs=net)
    # Random networks mostly drive every agent out of range at once; homing on random points
    # plus noise gives policies that keep some agents and complete some tasks.
    targets = torch.rand(12, 4, 2, generator=gen()) * 2 - 1
    homing = torch.stack([homing_vector(model, t) for t in targets])
    pop = initial_population(model, 12) * torch.linspace(0.05, 1.5, 12)[:, None] + homing
    sim = MOPBSSimulator(make_scenario(scenario))
    reward = make_reward("l1")
    ev = PopulationEvaluator(sim, model.q_net, reward).evaluate(pop, 2, gen(), collect=True)
    alone = [rollout_alone(model, v, scenario, "l1") for v in pop]
    assert ev.fitness.tolist() == [float(g) for g, _ in alone]
    assert len(set(ev.fitness.tolist())) > 2  # the check is not vacuous
    assert ev.env_steps == 2 * sum(s for _, s in alone)
    t = ev.transitions
    assert t.observations.shape[0] == ev.env_steps
    assert t.rewards.shape == t.alive.shape == t.dones.shape == (ev.env_steps, 4)
    assert torch.all(t.rewards[~t.alive] == 0)
    # Returns: the first step's rows (every episode's first, 12 x 2) hold their episode's whole reward.
    torch.testing.assert_close(t.returns[: 12 * 2].sum(0), t.rewards.sum(0))
    one = PopulationEvaluator(sim, model.q_net, reward).evaluate(pop[3:4], 1, gen(), collect=True).transitions
    torch.testing.assert_close(one.returns[:-1] - one.returns[1:], one.rewards[:-1])  # rows in time order
    torch.testing.assert_close(one.returns[-1], one.rewards[-1])


def test_a_rate_per_policy_explores_only_those_policies():
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(), buffer_size=100, policy_kwargs={"net_arch": []})
    home = homing_vector(model, torch.zeros(4, 2))  # holds position: every episode runs the horizon
    ev = PopulationEvaluator(MOPBSSimulator(make_scenario("paper")), model.q_net, make_reward("l1"))
    greedy = ev.evaluate(home[None], 1, gen(), collect=True).transitions.actions
    rates = torch.tensor([0.0, 0.5, 0.0])
    t = ev.evaluate(home.expand(3, -1), 1, gen(), rates, collect=True).transitions
    assert len(t.actions) == 3 * len(greedy)  # nobody is lost: every episode runs the horizon
    actions = t.actions.view(-1, 3, 4)  # (T, policy, agent): rows are step-major, policy-major within
    assert torch.equal(actions[:, 0], greedy) and torch.equal(actions[:, 2], greedy)
    own_greedy = model.q_net(t.observations).argmax(-1).view(-1, 3, 4)[:, 1]
    changed = (actions[:, 1] != own_greedy).float().mean()
    assert 0.3 < changed < 0.6  # about 0.5 * 7/8 of the explorer's actions are not its greedy ones
    with pytest.raises(ValueError, match=r"epsilon has shape \(2,\), expected one rate or \(3,\)"):
        ev.evaluate(home.expand(3, -1), 1, gen(), torch.tensor([0.1, 0.2]))


def test_random_scenario_policies_meet_the_same_episodes():
    scenario = make_scenario("random")
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(scenario=scenario), buffer_size=100)
    pop = initial_population(model, 3)
    sim = MOPBSSimulator(scenario)
    ev = PopulationEvaluator(sim, model.q_net).evaluate(pop, 4, gen(), keep_history=True)
    tasks = ev.final.tasks.view(3, 4, -1, 2)
    assert torch.equal(tasks[0], tasks[1]) and torch.equal(tasks[0], tasks[2])
    assert not torch.equal(tasks[0, 0], tasks[0, 1])
    assert ev.episode_fitness.shape == (3, 4)
    assert math.isclose(ev.fitness[0].item(), ev.episode_fitness[0].mean().item(), rel_tol=1e-6)


def test_population_shape_error():
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(), buffer_size=100)
    sim = MOPBSSimulator(make_scenario("paper"))
    with pytest.raises(ValueError, match=r"population has shape \(2, 5\), expected \(k, "):
        PopulationEvaluator(sim, model.q_net).evaluate(torch.zeros(2, 5), 1, gen())


def linear_model(scenario, heading=False):
    """A network without a hidden layer (``net_arch=[]``): each head is linear in the observation."""
    env = MOPBSEnv(scenario=scenario)
    return MultiHeadDQN("MlpPolicy", env, buffer_size=100, policy_kwargs={"net_arch": [], "heading": heading})


@pytest.mark.parametrize("heading", [False, True])
def test_the_relay_chain_plan_is_a_linear_q_function_of_position_and_task_flags(heading):
    """Why the default network has no hidden layer: with task flags observed, the full-score plan
    (two relays hold, two tips visit their two tasks in turn) is a linear Q-function, with 8 action
    values per head or with a 2-D heading per head."""
    scenario = make_scenario("paper", obs_task_flags=True)
    tasks = torch.tensor(scenario.tasks) / scenario.obs_scale
    relay = torch.tensor([[math.cos(a), math.sin(a)] for a in (math.pi / 4, -math.pi / 4)]) * 0.5
    model = linear_model(scenario, heading)
    targets = torch.stack([tasks[0], relay[0], tasks[2], relay[1]])
    vector = homing_vector(model, targets, switch={0: (0, tasks[1]), 2: (2, tasks[3])})
    ev = PopulationEvaluator(MOPBSSimulator(scenario), model.q_net).evaluate(vector[None], 1, gen())
    assert ev.fitness.item() == 8.0 and ev.reach.item() == 1.0


def test_the_nearest_task_chain_plan_is_a_linear_heading_policy_on_random_scenarios():
    """With each agent's nearest open task observed, tip 2j homing on its own and relay 2j + 1 on
    half of it is a linear heading head: it plays exactly like the scripted plan."""
    from erl_sb3.domains.mopbs.scripted import NearestTaskChainPolicy, run_policy

    scenario = make_scenario("random_nearest")
    model = linear_model(scenario, heading=True)
    nearest = scenario.obs_dim - 2 * scenario.n_agents  # first column of agent 0's nearest task
    with torch.no_grad():
        for p in model.q_net.parameters():
            p.zero_()
        for agent, head in enumerate(model.q_net.heads):
            tip = agent - agent % 2
            for d in range(2):
                head[0].weight[d, 3 * agent + d] = -1.0  # minus own position
                head[0].weight[d, nearest + 2 * tip + d] = 1.0 if agent == tip else 0.5
    sim = MOPBSSimulator(scenario)
    ev = PopulationEvaluator(sim, model.q_net).evaluate(model.parameters_to_vector()[None], 200, gen(7))
    final, _ = run_policy(sim, NearestTaskChainPolicy(sim), 200, seed=7)
    assert torch.equal(ev.episode_fitness[0], sim.global_reward(final).float())
    assert ev.fitness.item() > 7.0


def test_reach_measures_how_close_connected_agents_came_to_each_task():
    """Every agent heads east until it leaves the range at x = 21000: alive at x <= 20000 only."""
    scenario = make_scenario("paper")
    model = linear_model(scenario)
    east = homing_vector(model, torch.tensor([[1e5, 0.0]] * 4))
    home = homing_vector(model, torch.zeros(4, 2))
    evaluator = PopulationEvaluator(MOPBSSimulator(scenario), model.q_net)
    ev = evaluator.evaluate(torch.stack([east, home]), 1, gen(), keep_history=True)
    assert ev.fitness.tolist() == [0.0, 4.0]
    xs = torch.arange(0, 20001, 1000.0)
    covered = [1 - ((xs - tx) ** 2 + ty**2).sqrt().min() / 30000 for tx, ty in scenario.tasks]
    assert ev.reach[0].item() == pytest.approx(float(sum(covered)) / 4, rel=1e-5)
    # Agents that hover around the base: the closest point any of them visited, per task.
    visited = torch.cat([h.pos[1] for h in ev.history])  # (steps * agents, 2), all alive
    closest = torch.cdist(torch.tensor(scenario.tasks, dtype=torch.float64), visited.double()).amin(1)
    assert ev.reach[1].item() == pytest.approx(float((1 - closest / 30000).mean()), rel=1e-5)
    assert 0 < ev.reach[1] < 0.05 < ev.reach[0]
    assert ev.scores.shape == (2, 4) and torch.equal(ev.scores[:, 3], ev.reach)


def test_reach_bonus_breaks_ties_between_equal_g_only():
    scores = torch.tensor([[4.0, 0, 4, 0.9], [5.0, 1, 4, 0.1], [4.0, 0, 4, 0.2], [5.0, 1, 4, 0.3]])
    assert torch.equal(selection_fitness(scores, EAConfig()), scores[:, 0])
    ranked = selection_fitness(scores, EAConfig(reach_bonus=0.9))
    assert ranked.argsort(descending=True).tolist() == [3, 1, 0, 2]
    with pytest.raises(ValueError, match=r"ea.reach_bonus=1.0 is invalid: must be in \[0, 1\)"):
        EAConfig(reach_bonus=1.0)


@pytest.mark.parametrize("scenario", ["paper", "random"])
def test_compiled_and_plain_evaluations_are_identical(scenario):
    # Random networks (agents lost at varied steps) and walkers that all leave the range together at
    # step 21, inside a compiled block of 4 steps: the block is cut where the plain loop stops.
    sc = make_scenario(scenario, horizon=30)
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(scenario=sc), buffer_size=100, policy_kwargs={"net_arch": []})
    torch.manual_seed(0)
    walkers = homing_vector(model, torch.full((4, 2), 5.0))[None]  # far east: every agent is lost
    pop = torch.cat([torch.randn(5, walkers.shape[1]), walkers])
    plain = PopulationEvaluator(MOPBSSimulator(sc), model.q_net, make_reward("l1"))
    compiled = PopulationEvaluator(MOPBSSimulator(sc), model.q_net, make_reward("l1"), compile=True, chunk=4)
    a = plain.evaluate(pop, 3, torch.Generator().manual_seed(1), collect=True)
    b = compiled.evaluate(pop, 3, torch.Generator().manual_seed(1), collect=True)
    assert compiled._compiled is not None  # it did compile (no fallback)
    assert torch.equal(a.episode_fitness, b.episode_fitness) and torch.equal(a.scores, b.scores)
    assert (a.env_steps, a.batch_steps) == (b.env_steps, b.batch_steps)
    assert all(torch.equal(x, y) for x, y in zip(a.transitions, b.transitions, strict=True))
    walker_alone = plain.evaluate(walkers, 1, torch.Generator().manual_seed(1))
    assert walker_alone.batch_steps == 21 and walker_alone.fitness.item() == 0.0


def test_a_failing_compile_warns_and_evaluates_plain(monkeypatch):
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(), buffer_size=100, policy_kwargs={"net_arch": []})
    pop = torch.randn(3, model.parameters_to_vector().numel())
    sim = MOPBSSimulator(make_scenario("paper", horizon=20))
    compiled = PopulationEvaluator(sim, model.q_net, compile=True)

    def broken(*args, **kwargs):
        raise RuntimeError("no C++ compiler")

    compiled._compiled = broken
    with pytest.warns(UserWarning, match="torch.compile failed .*no C\\+\\+ compiler.*without it"):
        got = compiled.evaluate(pop, 2, torch.Generator().manual_seed(0))
    want = PopulationEvaluator(sim, model.q_net).evaluate(pop, 2, torch.Generator().manual_seed(0))
    assert torch.equal(got.episode_fitness, want.episode_fitness) and compiled._compiled is None


@pytest.mark.parametrize(("collect", "chunk"), [(False, None), (True, None), (True, 5)])
@pytest.mark.slow
def test_sharded_evaluation_on_a_two_node_ray_cluster_equals_the_local_one(
    ray_cluster, collect, chunk, monkeypatch
):
    """Two actors, one per node: the same scores and, in the same order, the same transitions; in
    one chunk per actor, and in eight chunks of about 5 episodes handed out as the actors free up."""
    from erl_sb3.ea import RayEvaluator

    if chunk:
        monkeypatch.setattr("erl_sb3.ea.sharded.CHUNK_EPISODES", chunk)

    env, reward = MOPBSEnv(scenario="random", reward="l2"), make_reward("l2")
    model = MultiHeadDQN("MlpPolicy", env, policy_kwargs={"net_arch": []}, seed=4)
    pop = initial_population(model, 13)  # not a multiple of the actors
    sim = MOPBSSimulator(env.scenario)
    local = PopulationEvaluator(sim, model.q_net, reward).evaluate(pop, 3, gen(5), collect=collect)
    sharded = RayEvaluator(sim, model.q_net, reward, actors=2).evaluate(pop, 3, gen(5), collect=collect)
    for field in ("fitness", "episode_fitness", "tasks", "agents_alive", "reach"):
        assert torch.equal(getattr(sharded, field), getattr(local, field)), field
    assert sharded.env_steps == local.env_steps and sharded.batch_steps == local.batch_steps
    assert torch.equal(sharded.final.done_tasks, local.final.done_tasks)
    assert (sharded.transitions is None) is not collect
    if collect:
        for a, b in zip(sharded.transitions, local.transitions, strict=True):
            assert torch.equal(a, b)


def test_the_archive_keeps_the_fittest_member_per_cell_and_lends_them_uniformly():
    from erl_sb3.domains.mopbs.state_archive import archive_dims, measures
    from erl_sb3.ea import EliteArchive

    archive = EliteArchive(solution_dim=3, dims=archive_dims(2, 2))  # 4 task subsets x 3 alive counts
    done = torch.tensor([[1, 0], [1, 0], [0, 1], [1, 1]], dtype=torch.bool)
    alive = torch.tensor([[1, 1], [1, 1], [1, 0], [0, 0]], dtype=torch.bool)
    final = MOPBSState(torch.zeros(4, 2, 2), alive, done, torch.zeros(4, 2, 2), 10)
    cells = measures(final, 4, 1)
    assert cells.tolist() == [[1.5, 2.5], [1.5, 2.5], [2.5, 1.5], [3.5, 0.5]]  # bitmask, alive
    vectors = torch.arange(12, dtype=torch.float32).view(4, 3)
    archive.add(vectors, torch.tensor([1.0, 3.0, 2.0, 0.5]), cells)
    assert len(archive) == 3  # members 0 and 1 share a cell: the fitter one (1) stays
    state = archive.state_dict()
    assert state["objective"].tolist() == [3.0, 2.0, 0.5]
    drawn, fitness = archive.sample(3000, gen())
    counts = {f: int((fitness == f).sum()) for f in (3.0, 2.0, 0.5)}
    assert all(900 < c < 1100 for c in counts.values())  # uniform over cells, not fitness
    assert torch.equal(drawn[fitness == 3.0][0], vectors[1])
    again = EliteArchive(solution_dim=3, dims=archive_dims(2, 2))
    again.load_state_dict(state)
    assert all(torch.equal(again.state_dict()[k], v) for k, v in state.items())
    with pytest.raises(ValueError, match="at most 16 tasks"):
        EliteArchive(solution_dim=3, dims=archive_dims(17, 2))


def test_archive_parents_are_drawn_for_the_configured_share_of_children():
    from erl_sb3.ea import EliteArchive, breed

    archive = EliteArchive(solution_dim=4, dims=(2, 2))  # one task, one agent
    stone = torch.full((1, 4), 7.0)
    archive.add(stone, torch.tensor([0.0]), torch.tensor([[1.5, 1.5]]).numpy())
    pop, fitness = torch.zeros(10, 4), torch.arange(10.0)
    cfg = EAConfig(population_size=10, archive_share=0.5, mutation_prob=0.0, crossover_prob=1.0)
    rows = torch.arange(4)
    seen = {}

    def vary(children, a, b, fa, fb):
        seen.update(b=b, fb=fb)
        return children

    _, parents = breed(pop, fitness, 40, cfg, rows, gen(), vary, archive)
    from_stone = (seen["b"] == 7.0).all(1)
    assert bool(from_stone[:20].all()) and not bool(from_stone[20:].any())
    assert bool((seen["fb"][:20] == 0.0).all())  # with the stone's own fitness
    assert len(parents) == 40 + 20  # the archive's parents are no population members


def test_a_followed_point_makes_the_nearest_task_chain_a_homing_plan():
    """homing_vector(follow=...) on random_nearest: tips follow their own nearest open task, relays
    half of their tip's; the greedy team plays the scripted nearest-task chain, move for move."""
    from erl_sb3.domains.mopbs.homing import observed_points
    from erl_sb3.domains.mopbs.scripted import NearestTaskChainPolicy, run_policy

    scenario = make_scenario("random_nearest")
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(scenario=scenario), buffer_size=100,
                         policy_kwargs={"net_arch": [], "heading": True})  # fmt: skip
    points = observed_points(scenario)  # after positions, alive flags and task flags: tasks, then nearest
    assert points == [3 * 4 + 4 + 2 * j for j in range(8)]
    nearest = points[4:]
    follow = {i: (nearest[i - i % 2], 1.0 if i % 2 == 0 else 0.5) for i in range(4)}
    plan = homing_vector(model, torch.zeros(4, 2), follow=follow)
    sim = MOPBSSimulator(scenario)
    ev = PopulationEvaluator(sim, model.q_net).evaluate(plan[None], 50, gen(), start=sim.reset(50, seed=3))
    final, _ = run_policy(sim, NearestTaskChainPolicy(sim), 50, seed=3)
    assert torch.equal(ev.episode_fitness[0], sim.global_reward(final))


@pytest.mark.parametrize("heading", [True, False])
def test_the_batched_random_plans_are_homing_vectors_one_by_one(heading):
    """plan_vectors builds every plan at once: the same vectors as homing_vector, plan by plan."""
    from erl_sb3.domains.mopbs.homing import observed_points, plan_vectors, random_plans

    scenario = make_scenario("random_nearest")
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(scenario=scenario), buffer_size=100,
                         policy_kwargs={"net_arch": [], "heading": heading})  # fmt: skip
    plans = random_plans(40, 4, 1.2, gen(), observed_points(scenario))
    assert 0 < int((plans.column >= 0).sum()) < 160  # some agents follow a point, some do not
    batched = plan_vectors(model, plans)
    for m in range(40):
        follow = {i: (int(c), float(plans.share[m, i])) for i, c in enumerate(plans.column[m]) if c >= 0}
        assert torch.equal(batched[m], homing_vector(model, plans.targets[m], follow=follow))


def test_an_evaluation_goes_on_from_a_history_state_as_the_whole_episode_did():
    """From the states of step t of a deterministic rollout (the nearest-task chain, which does
    its tasks after t), the same policy ends where the whole episode ended, in the steps that
    were left; other policies go on from those states too."""
    from erl_sb3.domains.mopbs.homing import observed_points

    scenario = make_scenario("random_nearest")
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(scenario=scenario), buffer_size=100,
                         policy_kwargs={"net_arch": [], "heading": True})  # fmt: skip
    nearest = observed_points(scenario)[4:]
    chain = homing_vector(
        model, torch.zeros(4, 2), follow={i: (nearest[i - i % 2], 1.0 - 0.5 * (i % 2)) for i in range(4)}
    )
    other = homing_vector(model, torch.full((4, 2), 0.1))
    ev = PopulationEvaluator(MOPBSSimulator(scenario), model.q_net, make_reward("l1"))
    whole = ev.evaluate(chain[None], 2, gen(), keep_history=True)
    t = 7
    assert bool(
        (whole.history[t].done_tasks.sum(1) < whole.final.done_tasks.sum(1)).all()
    )  # tasks done after t
    rest = ev.evaluate(chain[None], 2, gen(), start=whole.history[t])
    assert (
        torch.equal(rest.episode_fitness, whole.episode_fitness) and rest.batch_steps == whole.batch_steps - t
    )
    both = ev.evaluate(torch.stack([chain, other]), 2, gen(), start=whole.history[t], collect=True)
    assert torch.equal(both.episode_fitness[0], whole.episode_fitness[0])
    assert torch.equal(both.transitions.observations[:4], ev.sim.observe(whole.history[t]).repeat(2, 1))
    with pytest.raises(ValueError, match="start holds 2 episodes, expected 3"):
        ev.evaluate(chain[None], 3, gen(), start=whole.history[t])
    # Episodes at their own times ((E,) t): each goes on as it would alone and stops at its horizon.
    times = [3, whole.batch_steps - 1]
    mixed = MOPBSState(*(torch.stack([getattr(whole.history[s], f)[e] for e, s in enumerate(times)])
                         for f in ("pos", "alive", "done_tasks", "tasks")), torch.tensor(times))  # fmt: skip
    pop = torch.stack([chain, other])
    out = ev.evaluate(pop, 2, gen(), start=mixed, collect=True)
    alone = [ev.evaluate(pop, 1, gen(), start=MOPBSState(*(x[e : e + 1] for x in mixed[:4]), s), collect=True)
             for e, s in enumerate(times)]  # fmt: skip
    for e, a in enumerate(alone):
        assert torch.equal(out.episode_fitness[:, e], a.episode_fitness[:, 0])
        assert torch.equal(out.final.pos[e::2], a.final.pos)
    assert out.env_steps == sum(a.env_steps for a in alone)
    assert len(out.transitions.actions) == sum(len(a.transitions.actions) for a in alone)
    torch.testing.assert_close(  # the returns of the episodes' rest, the held steps left out
        out.transitions.returns.sum(0), sum(a.transitions.returns.sum(0) for a in alone)
    )
