"""The swarm scenario families: 16 to 64 AUVs, laid out so that the chains for any N score the
maximum on the fixed ones and under their current, and random ones that leave them headroom."""

import math

import pytest
import torch

from erl_sb3.domains.mopbs import MOPBSSimulator, make_scenario
from erl_sb3.domains.mopbs.scripted import chain_depth, chain_plan, reference_scores


@pytest.mark.parametrize(("name", "agents", "tasks", "depth"),
                         [("swarm16", 16, 16, 2), ("swarm32", 32, 32, 3), ("swarm64", 64, 64, 4), ("swarm16_32", 16, 32, 2)])  # fmt: skip
def test_the_fixed_swarms_need_multi_hop_chains_and_the_chains_score_the_maximum(name, agents, tasks, depth):
    scenario = make_scenario(name)
    sim = MOPBSSimulator(scenario)
    assert (scenario.n_agents, len(scenario.tasks)) == (agents, tasks)
    far = max(math.dist(t, scenario.base) for t in scenario.tasks)
    assert far > scenario.comm_range * (depth - 1) and chain_depth(far, sim) == depth
    depths, shares = chain_plan(sim.fixed_tasks, sim)
    assert set(depths) == {depth} and sum(len(s) for s in shares) == tasks  # every task in some tip's share
    refs = reference_scores(scenario, episodes=1)
    assert refs["chain"] == tasks + agents  # every task done, every robot linked at the end
    assert refs["hold"] == agents
    current = reference_scores(make_scenario(f"{name}_current"), episodes=1) if tasks == agents else None
    if current is not None:
        assert current["chain"] == tasks + agents


@pytest.mark.parametrize("agents", [16, 32])
def test_the_random_swarms_draw_their_tasks_and_leave_the_chains_headroom(agents):
    scenario = make_scenario(f"swarm{agents}_random")
    assert scenario.random_tasks.n_tasks == agents and scenario.obs_nearest_task
    refs = reference_scores(scenario, episodes=10)
    # Every robot linked and some tasks done, but not every task in every episode: a plan to find.
    assert agents < refs["chain"] < 2 * agents
    assert refs["chain"] > max(refs["relay"], refs["nearest"], refs["random"])


def test_the_shifted_family_turns_the_bearings_and_keeps_the_observation():
    train, shifted = make_scenario("swarm16_random"), make_scenario("swarm16_random_shifted")
    assert shifted.obs_columns == train.obs_columns and shifted.horizon == train.horizon
    assert (
        shifted.random_tasks.bearing == (-45.0, 135.0)
        and shifted.random_tasks.radius == train.random_tasks.radius
    )
    state = MOPBSSimulator(shifted).reset(200)
    bearing = torch.rad2deg(
        torch.atan2(state.tasks[..., 1], state.tasks[..., 0])
    )  # relative to the base at 0
    assert bool((bearing > -45.5).all() and (bearing < 135.5).all()) and bool((bearing > 90).any())
