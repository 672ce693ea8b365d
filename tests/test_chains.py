"""Relay chains for any N and any layout (``scripted:chain``): the plan, and on random layouts, in
both action spaces, no robot ever lost by the simulator's own link rule and every reachable task done."""

import math

import pytest
import torch

from erl_sb3.domains.mopbs import MOPBSSimulator, make_scenario
from erl_sb3.domains.mopbs.scripted import ChainPolicy, chain_depth, chain_plan, reference_scores


def test_the_plan_builds_as_many_chains_as_the_robots_allow_each_as_deep_as_its_farthest_task():
    sim = MOPBSSimulator(make_scenario("paper"))
    depths, shares = chain_plan(sim.fixed_tasks, sim)
    assert depths == [2, 2] and sorted(i for s in shares for i in s) == [0, 1, 2, 3]  # the paper's two pairs
    assert [len(s) for s in shares] == [2, 2]
    scale = MOPBSSimulator(make_scenario("scale"))
    assert chain_plan(scale.fixed_tasks, scale)[0] == [2, 2, 2, 2]
    # Hops are comm_range - 3 speed = 17000 long: 60000 needs 4 robots, 100000 more than the 4 there are.
    far = MOPBSSimulator(make_scenario("paper", tasks=[[60000.0, 0.0], [0.0, 100000.0], [0.0, -30000.0]]))
    assert chain_depth(60000.0, far) == 4 and chain_depth(100000.0, far) == 6
    depths, shares = chain_plan(far.fixed_tasks, far)
    assert depths == [4] and shares == [[0, 2]]  # one chain of all four; the unreachable task left out
    with pytest.raises(ValueError, match="ChainPolicy needs comm_range > 3 \\* speed"):
        ChainPolicy(MOPBSSimulator(make_scenario("paper", speed=7000.0)))


@pytest.mark.filterwarnings("ignore:every task lies within comm_range")
@pytest.mark.parametrize("actions", ["moves", "heading"])
def test_on_random_layouts_no_robot_is_ever_lost_and_every_reachable_task_is_done(actions):
    generator = torch.Generator().manual_seed(1 if actions == "moves" else 2)
    for _ in range(8):
        n, k = (int(torch.randint(1, hi, (1,), generator=generator)) for hi in (11, 13))
        speed = float(torch.empty(()).uniform_(500.0, 1500.0, generator=generator))
        radius = torch.rand(k, generator=generator, dtype=torch.float64) * 64000.0
        bearing = torch.rand(k, generator=generator, dtype=torch.float64) * 2 * math.pi
        tasks = torch.stack([radius * bearing.cos(), radius * bearing.sin()], -1).tolist()
        sim = MOPBSSimulator(
            make_scenario("paper", n_agents=n, tasks=tasks, speed=speed, horizon=1500, actions=actions)
        )
        history = sim.rollout(sim.reset(2), ChainPolicy(sim))
        assert all(bool(h.alive.all()) for h in history), (n, tasks, speed)
        reachable = sum(chain_depth(math.hypot(x, y), sim) <= n for x, y in tasks)
        assert (history[-1].done_tasks.sum(-1) >= reachable).all(), (n, tasks, speed)


def test_the_chains_score_the_maximum_where_the_relay_chain_does_and_more_on_random_tasks():
    for name, best in (("paper", 8.0), ("scale", 16.0), ("headings", 12.0)):
        assert reference_scores(make_scenario(name), episodes=8)["chain"] == best
    random = reference_scores(make_scenario("random_nearest"), episodes=200)
    assert random["chain"] > random["nearest"] > random["relay"]  # 7.82, 7.58, 6.95
