"""Continuous headings (a scenario's ``actions: heading``): the step rule, the spaces and checks of
every env, the scripted plans in both action spaces, and the ``headings`` benchmark's claim."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import erl_sb3
from erl_sb3 import MOPBSEnv, MOPBSVecEnv
from erl_sb3.domains.mopbs import MOPBSSimulator
from erl_sb3.domains.mopbs.envs.pettingzoo_env import parallel_env
from erl_sb3.domains.mopbs.scenario import make_scenario
from erl_sb3.domains.mopbs.scripted import RandomPolicy, make_policy, reference_scores, run_policy
from erl_sb3.utils.compass import action_directions


def test_a_heading_of_k_quarter_pis_is_move_k_and_the_other_rules_are_the_same():
    moves = MOPBSSimulator(make_scenario("paper_flags"))
    headings = MOPBSSimulator(make_scenario("paper_flags", actions="heading"))
    assert headings.continuous and not moves.continuous
    generator, relay = torch.Generator().manual_seed(0), make_policy("relay", moves)
    a, b = moves.reset(16), headings.reset(16)
    for t in range(70):  # noisy relay chains do tasks; then all go east, and the links break
        k = torch.where(torch.rand(16, 4, generator=generator) < 0.2, torch.randint(8, (16, 4), generator=generator),
                        relay(a)) if t < 50 else torch.zeros(16, 4, dtype=torch.int64)  # fmt: skip
        a, b = moves.step(a, k), headings.step(b, k * (math.pi / 4))
        torch.testing.assert_close(b.pos, a.pos, rtol=1e-5, atol=0.1)  # cos, sin in float32
        assert torch.equal(b.alive, a.alive) and torch.equal(b.done_tasks, a.done_tasks)
    assert (~a.alive).any() and a.done_tasks.any()


def test_a_robot_moves_speed_along_any_angle_and_a_lost_one_stays():
    sim = MOPBSSimulator(make_scenario("paper", actions="heading", speed=700.0))
    state = sim.reset(1)
    angles = torch.tensor([[0.3, -2.0, 7.0, math.pi]])
    moved = sim.step(state, angles)
    expected = 700.0 * torch.stack([angles.cos(), angles.sin()], -1)
    torch.testing.assert_close(moved.pos, expected)
    lost = state._replace(alive=torch.tensor([[True, False, True, True]]))
    assert torch.equal(sim.step(lost, angles).pos[0, 1], lost.pos[0, 1])


def test_the_gymnasium_env_has_a_box_of_headings_and_passes_both_checkers():
    env = MOPBSEnv("headings")
    assert env.action_space == gym.spaces.Box(-math.pi, math.pi, (8,), np.float32)
    with pytest.warns(UserWarning, match="symmetric and normalized"):  # gymnasium's advice, not an error
        check_env(env, skip_render_check=True)
    sb3_check_env(MOPBSEnv("headings"), warn=False)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected \(8,\), finite heading angles in radians; got \[nan"):
        env.step([math.nan] * 8)
    with pytest.raises(ValueError, match=r"actions of shape \(7,\) are invalid: expected \(8,\)"):
        env.step([0.0] * 7)
    moves = MOPBSEnv("headings_moves")
    moves.reset(seed=0)
    with pytest.raises(ValueError, match=r"ints in \[0, 8\)"):
        moves.step([0.5] * 8)


def test_pettingzoo_gives_each_robot_its_heading_and_passes_the_parallel_api_test():
    env = parallel_env(scenario="headings")
    assert env.action_space("auv_3") == gym.spaces.Box(-math.pi, math.pi, (1,), np.float32)
    parallel_api_test(env, num_cycles=40)
    env.reset(seed=1)
    _, _, _, _, infos = env.step({a: np.array([0.25], np.float32) for a in env.agents})
    single = MOPBSEnv("headings")
    single.reset(seed=1)
    _, _, _, _, info = single.step(np.full(8, 0.25, np.float32))
    assert infos["auv_0"]["global_reward"] == info["global_reward"]
    np.testing.assert_array_equal(env.state(), single._obs())


def test_the_vector_envs_step_headings_as_the_single_env_does():
    n = 3
    ours = gym.make_vec(
        erl_sb3.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", scenario="headings"
    )
    sync = gym.make_vec(erl_sb3.ENV_ID, num_envs=n, vectorization_mode="sync", scenario="headings")
    assert ours.action_space == sync.action_space == gym.spaces.Box(-math.pi, math.pi, (n, 8), np.float32)
    np.testing.assert_array_equal(ours.reset(seed=2)[0], sync.reset(seed=2)[0])
    rng = np.random.default_rng(0)
    for _ in range(70):  # past the horizon of 30: rows restart
        actions = rng.uniform(-math.pi, math.pi, (n, 8)).astype(np.float32)
        for mine, theirs in zip(ours.step(actions)[:4], sync.step(actions)[:4], strict=True):
            np.testing.assert_allclose(mine, theirs, atol=1e-6)
    venv = MOPBSVecEnv(n, scenario="headings")
    assert venv.action_space == gym.spaces.Box(-math.pi, math.pi, (8,), np.float32)
    venv.reset()
    venv.step(np.zeros((n, 8), np.float32))


def test_every_scripted_plan_plays_headings_and_the_random_walk_draws_angles():
    sim = MOPBSSimulator(make_scenario("headings"))
    for name in ("random", "nearest", "relay"):
        final, history = run_policy(sim, make_policy(name, sim), 4)
        assert len(history) == sim.horizon + 1 and final.alive.shape == (4, 8)
    state = sim.reset(64)
    angles = RandomPolicy(sim, seed=3)(state)
    assert angles.dtype == torch.float32 and angles.abs().max() <= math.pi and angles.std() > 1.5
    relay = make_policy("relay", sim)(state)
    assert relay.dtype == torch.float32  # straight lines, not the 8 moves


def test_on_headings_the_straight_chain_has_the_maximum_and_no_plan_of_moves_completes_a_task():
    headings, moves = make_scenario("headings"), make_scenario("headings_moves")
    assert headings.actions == "heading" and moves.actions == "moves"
    assert reference_scores(headings, episodes=4)["relay"] == headings.max_global_reward == 12
    assert reference_scores(moves, episodes=4)["relay"] == 8  # every robot kept, no task
    # Each move's octile length, max(|dx|, |dy|) + (sqrt 2 - 1) min(|dx|, |dy|), is `speed`, so after
    # m moves a robot lies within octile distance m * speed of the base: to come within task_radius
    # of a task it needs m >= (octile(task) - task_radius * max octile/euclid) / speed.
    unit = action_directions().abs()
    octile = unit.amax(-1) + (math.sqrt(2) - 1) * unit.amin(-1)
    torch.testing.assert_close(octile, torch.ones(8, dtype=torch.float64))
    worst = math.cos(math.pi / 8) + (math.sqrt(2) - 1) * math.sin(math.pi / 8)  # 22.5 degrees off
    for x, y in moves.tasks:
        ax, ay = abs(x - moves.base[0]), abs(y - moves.base[1])
        fewest = (max(ax, ay) + (math.sqrt(2) - 1) * min(ax, ay) - worst * moves.task_radius) / moves.speed
        assert fewest > moves.horizon + 1  # at least 32 moves against a horizon of 30
        straight = (math.hypot(ax, ay) - headings.task_radius) / headings.speed
        assert straight < headings.horizon  # 29 steps


def test_a_scenario_refuses_an_unknown_action_space():
    with pytest.raises(
        ValueError, match=r"scenario\.actions='jump' is invalid: choose one of moves, heading"
    ):
        make_scenario("paper", actions="jump")
