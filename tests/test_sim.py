"""The SPEC step rules, each by a hand-made case, and the batched core against the Gymnasium env."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import erl_sb3
from erl_sb3.domains.mopbs import MOPBSSimulator, MOPBSState, kernels, make_scenario
from erl_sb3.domains.mopbs.scripted import RandomPolicy, RelayChainPolicy, run_policy

E, NE, N, W, S = 0, 1, 2, 4, 6

# The hand-made line scenarios put tasks inside comm range on purpose.
pytestmark = pytest.mark.filterwarnings("ignore:every task lies within comm_range")


@pytest.fixture(autouse=True, params=["numba", "torch"])
def kernel(request):
    """Every rule's hand-made case holds for the numba kernels and for the torch rules."""
    with kernels.use(request.param == "numba"):
        yield request.param


def line_scenario(**kw):
    """Base at the origin, comm_range 2000, speed 1000, one far task on the x axis."""
    args = dict(
        tasks=[[10000.0, 0.0]], n_agents=2, comm_range=2000.0, speed=1000.0, task_radius=500.0, horizon=20
    )
    args.update(kw)
    return make_scenario(args)


def state_of(sim, pos, alive=None, done=None, t=0):
    pos = torch.tensor([pos], dtype=torch.float32)
    n = pos.shape[1]
    alive = torch.tensor([alive if alive is not None else [True] * n])
    k = sim.n_tasks
    done = torch.tensor([done if done is not None else [False] * k])
    tasks = sim.fixed_tasks.expand(1, -1, -1)
    return MOPBSState(pos, alive, done, tasks, t)


def act(*a):
    return torch.tensor([a])


def test_two_hop_chain_survives_then_tip_dies_when_relay_walks_away():
    sim = MOPBSSimulator(line_scenario())
    # Relay at 1500 (linked to base), tip at 3000: 1500 from relay, 3000 from the base.
    s = state_of(sim, [[3000.0, 0.0], [1500.0, 0.0]])
    s = sim.step(s, act(E, E))  # tip 4000, relay 2500: relay now out of direct range too
    assert s.alive.tolist() == [[False, False]]
    s = state_of(sim, [[3000.0, 0.0], [1000.0, 0.0]])
    s = sim.step(s, act(E, E))  # tip 4000, relay 2000: relay in range (<=), tip 2000 from relay
    assert s.alive.tolist() == [[True, True]]
    assert math.dist(s.pos[0, 0].tolist(), (0, 0)) > sim.scenario.comm_range
    s = sim.step(s, act(N, W))  # relay walks back to 1000: tip at (4000, 1000) is 3162 from it
    assert s.alive.tolist() == [[False, True]]


def test_dead_agent_neither_moves_relays_nor_completes():
    sim = MOPBSSimulator(line_scenario(tasks=[[1000.0, 0.0]], comm_range=5000.0))
    # Agent 0 dead next to the task; agent 1 far out, linked only through agent 0's position.
    s = state_of(sim, [[1000.0, 0.0], [8000.0, 0.0]], alive=[False, True])
    s2 = sim.step(s, act(E, E))
    assert torch.equal(s2.pos[0, 0], s.pos[0, 0])  # does not move
    assert not s2.done_tasks.any()  # does not complete the task it sits on
    assert s2.alive.tolist() == [[False, False]]  # does not relay agent 1 (9000 from base)


def test_task_completed_in_the_same_step_the_finder_dies():
    sim = MOPBSSimulator(line_scenario(tasks=[[3000.0, 0.0]]))
    s = state_of(sim, [[2000.0, 0.0], [0.0, 0.0]])
    s = sim.step(s, act(E, W))
    assert s.done_tasks.tolist() == [[True]]
    assert s.alive.tolist() == [[False, True]]
    assert sim.global_reward(s).item() == 2.0  # the task stays counted after its finder is lost


def test_task_counts_once_when_two_agents_reach_it():
    sim = MOPBSSimulator(line_scenario(tasks=[[1000.0, 0.0]], comm_range=5000.0))
    s = sim.step(state_of(sim, [[0.0, 0.0], [2000.0, 0.0]]), act(E, W))
    assert s.done_tasks.sum().item() == 1
    assert sim.global_reward(s).item() == 3.0
    s = sim.step(s, act(E, W))  # staying done does not add anything
    assert sim.global_reward(s).item() == 3.0


def test_task_done_before_finder_died_stays_counted():
    sim = MOPBSSimulator(line_scenario(tasks=[[2000.0, 0.0]]))
    s = state_of(sim, [[1000.0, 0.0], [0.0, 0.0]])
    s = sim.step(s, act(E, S))  # reaches the task at 2000, still in range
    assert s.done_tasks.tolist() == [[True]] and s.alive.all()
    s = sim.step(s, act(E, S))  # walks out of range and dies
    assert s.alive.tolist() == [[False, True]]
    assert s.done_tasks.tolist() == [[True]]
    assert sim.global_reward(s).item() == 2.0


def test_terminates_when_all_dead_and_truncates_at_horizon():
    env = erl_sb3.MOPBSEnv(scenario=line_scenario(n_agents=1, horizon=5))
    env.reset(seed=0)
    for _ in range(2):
        _, _, term, trunc, info = env.step([E])
        assert not term and not trunc
    _, _, term, trunc, info = env.step([E])  # at 3000 > 2000: lost
    assert term and not trunc
    assert info["global_reward"] == 0 and info["agents_alive"] == 0
    env.reset(seed=0)
    for i in range(5):
        _, _, term, trunc, info = env.step([W if i % 2 else E])
    assert trunc and not term
    assert info["global_reward"] == 1 and info["tasks_completed"] == 0


def test_episode_return_is_g():
    # The default reward is the sparse G: the episode's return is exactly G, for random play.
    env = erl_sb3.MOPBSEnv()
    for seed in range(5):
        env.reset(seed=seed)
        env.action_space.seed(seed)
        total = 0.0
        while True:
            _, r, term, trunc, info = env.step(env.action_space.sample())
            total += r
            if term or trunc:
                break
        assert info["global_reward"] == info["tasks_completed"] + info["agents_alive"]
        assert total == info["global_reward"]


def test_episode_return_is_g_when_every_agent_is_lost_after_a_task():
    # One agent completes the task at 2000 and is lost at 3000: G = 1 task + 0 alive.
    env = erl_sb3.MOPBSEnv(scenario=line_scenario(n_agents=1, horizon=5, tasks=[[2000.0, 0.0]]))
    env.reset(seed=0)
    steps = [env.step([E]) for _ in range(3)]
    _, _, term, _, info = steps[-1]
    assert term and info["global_reward"] == 1 and info["tasks_completed"] == 1
    assert info["agents_alive"] == 0
    assert [r for _, r, *_ in steps] == [0.0, 0.0, 1.0]


def test_g_is_in_the_info_of_a_step_cut_short_by_a_time_limit():
    env = gym.wrappers.TimeLimit(erl_sb3.MOPBSEnv(), max_episode_steps=3)
    env.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, info = env.step(env.action_space.sample())
    assert trunc and not term
    assert info["global_reward"] == info["tasks_completed"] + info["agents_alive"]


def test_relay_chains_score_full_marks_and_random_scores_about_four():
    sim = MOPBSSimulator(make_scenario("paper"))
    final, history = run_policy(sim, RelayChainPolicy(sim), 8)
    assert sim.global_reward(final).tolist() == [8.0] * 8
    assert history[70].done_tasks.all()
    final, _ = run_policy(sim, RandomPolicy(sim, seed=0), 200)
    g = sim.global_reward(final)
    assert 3.5 < g.mean().item() <= 4.0
    assert not final.done_tasks.any()


def test_batched_core_and_gym_env_give_identical_trajectories():
    scenario = make_scenario("random")
    sim = MOPBSSimulator(scenario)
    gen = torch.Generator().manual_seed(7)
    actions = torch.randint(8, (scenario.horizon, 3, scenario.n_agents), generator=gen)
    # The env draws its random tasks from its own seeded stream: align the batch on them.
    envs = [erl_sb3.MOPBSEnv(scenario=scenario) for _ in range(3)]
    obs = [e.reset(seed=10 + i)[0] for i, e in enumerate(envs)]
    tasks = torch.stack([e.state.tasks[0] for e in envs])
    state = sim.reset(3)._replace(tasks=tasks)
    np.testing.assert_array_equal(sim.observe(state).numpy(), np.stack(obs))
    for t in range(scenario.horizon):
        state = sim.step(state, actions[t])
        for i, e in enumerate(envs):
            o, *_ = e.step(actions[t, i].numpy())
            np.testing.assert_array_equal(o, sim.observe(state)[i].numpy())
    g = sim.global_reward(state)
    assert [e.episode_summary()["global_reward"] for e in envs] == g.int().tolist()


def test_same_seed_same_episode():
    def episode(seed):
        env = gym.make("erl_sb3/MOPBS-v0", scenario="random")
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        trace = [obs]
        for _ in range(30):
            trace.append(env.step(env.action_space.sample())[0])
        return np.stack(trace)

    np.testing.assert_array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3), episode(4))
    sim = MOPBSSimulator(make_scenario("random"))
    assert torch.equal(sim.reset(4, seed=1).tasks, sim.reset(4, seed=1).tasks)


def test_observation_layout_and_switches():
    scenario = make_scenario("paper", obs_task_flags=True, obs_task_positions=True, obs_time=True)
    sim = MOPBSSimulator(scenario)
    s = sim.step(sim.reset(1), torch.tensor([[E, N, W, S]]))
    obs = sim.observe(s)[0]
    assert obs.shape == (scenario.obs_dim,) == (3 * 4 + 4 + 8 + 1,)
    np.testing.assert_allclose(
        obs[:12].numpy(), [1 / 30, 0, 1, 0, 1 / 30, 1, -1 / 30, 0, 1, 0, -1 / 30, 1], atol=1e-6
    )
    np.testing.assert_allclose(obs[16:18].numpy(), np.array([11480.503, 27716.386]) / 30000, rtol=1e-6)
    assert obs[-1].item() == pytest.approx(0.99)


def test_nearest_task_observation_skips_done_tasks_and_falls_back_to_the_base():
    sim = MOPBSSimulator(line_scenario(tasks=[[10000.0, 0.0], [0.0, 6000.0]], obs_nearest_task=True))
    assert sim.scenario.obs_dim == 3 * 2 + 2 * 2
    s = state_of(sim, [[7000.0, 0.0], [0.0, 1000.0]])
    np.testing.assert_allclose(sim.observe(s)[0, 6:].numpy(), np.array([10000, 0, 0, 6000]) / 30000)
    s = state_of(sim, [[7000.0, 0.0], [0.0, 1000.0]], done=[True, False])
    np.testing.assert_allclose(sim.observe(s)[0, 6:].numpy(), np.array([0, 6000, 0, 6000]) / 30000)
    s = state_of(sim, [[7000.0, 0.0], [0.0, 1000.0]], done=[True, True])
    assert torch.equal(sim.observe(s)[0, 6:], torch.zeros(4))
    with pytest.raises(ValueError, match=r"scenario\.obs_nearest_task=1 is invalid: expected true or false"):
        make_scenario("paper", obs_nearest_task=1)


def test_ocean_current_drifts_alive_agents_only():
    sim = MOPBSSimulator(line_scenario(current={"velocity": [0.0, 100.0]}))
    s = state_of(sim, [[0.0, 0.0], [5000.0, 0.0]], alive=[True, False])
    s = sim.step(s, act(E, E))
    np.testing.assert_allclose(s.pos[0].numpy(), [[1000.0, 100.0], [5000.0, 0.0]])


def test_random_scenario_draws_tasks_in_range():
    scenario = make_scenario("random")
    sim = MOPBSSimulator(scenario)
    tasks = sim.reset(500, seed=0).tasks
    r = tasks.norm(dim=-1)
    bearing = torch.rad2deg(torch.atan2(tasks[..., 1], tasks[..., 0]))
    assert r.min() >= 25000 - 1e-2 and r.max() <= 35000 + 1e-2
    assert bearing.min() >= -90 and bearing.max() <= 90
    assert tasks.std(0).min() > 1000  # really drawn per episode


def test_sorted_random_tasks_are_the_same_draws_numbered_by_bearing():
    unsorted = MOPBSSimulator(make_scenario("random")).reset(200, seed=0).tasks
    tasks = MOPBSSimulator(make_scenario("random_sorted")).reset(200, seed=0).tasks
    assert (torch.atan2(tasks[..., 1], tasks[..., 0]).diff(dim=-1) >= 0).all()
    order = torch.atan2(unsorted[..., 1], unsorted[..., 0]).argsort(-1)
    assert torch.equal(unsorted.gather(1, order.unsqueeze(-1).expand(-1, -1, 2)), tasks)
    assert not torch.equal(tasks, unsorted)
    with pytest.raises(ValueError, match=r"random_tasks\.sort_by_bearing='yes' is invalid"):
        make_scenario("random", random_tasks={"sort_by_bearing": "yes"})


def test_trajectory_png(tmp_path):
    from erl_sb3.domains.mopbs.render import save_trajectory

    env = gym.make("erl_sb3/MOPBS-v0", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    for _ in range(10):
        env.step(env.action_space.sample())
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    path = save_trajectory(tmp_path / "t.png", env.scenario, **env.trajectory())
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_env_passes_gymnasium_and_sb3_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for name in ("paper", "random", "random_nearest", "random_sorted", "current"):
        check_env(gym.make("erl_sb3/MOPBS-v0", scenario=name).unwrapped)
    sb3_check_env(erl_sb3.MOPBSEnv())


def test_pettingzoo_parallel_api():
    pytest.importorskip("pettingzoo")
    from pettingzoo.test import parallel_api_test

    from erl_sb3.domains.mopbs.envs.pettingzoo_env import parallel_env

    parallel_api_test(parallel_env(reward="l2"), num_cycles=150)
    env = parallel_env()
    obs, _ = env.reset(seed=0)
    assert sorted(obs) == ["auv_0", "auv_1", "auv_2", "auv_3"]
    assert obs["auv_0"] is not obs["auv_1"]  # each agent its own array
    obs["auv_0"][0] = 123.0
    assert obs["auv_1"][0] != 123.0
    np.testing.assert_array_equal(env.state(), obs["auv_1"])
    assert env.state() in env.state_space and env.state_space == env.observation_space("auv_0")


def test_pettingzoo_render_test_passes():
    pytest.importorskip("pettingzoo")
    from pettingzoo.test import render_test
    from pettingzoo.utils.conversions import parallel_to_aec

    from erl_sb3.domains.mopbs.envs.pettingzoo_env import parallel_env

    render_test(lambda render_mode=None: parallel_to_aec(parallel_env(render_mode=render_mode)))


def test_human_render_draws_a_window_and_returns_none():
    import matplotlib.pyplot as plt

    env = erl_sb3.MOPBSEnv(render_mode="human")
    env.reset(seed=0)
    assert env.step(env.action_space.sample())[0] is not None and env.render() is None
    assert plt.fignum_exists(env._window.number) and env._window.axes[0].get_title().startswith("G = ")
    env.close()
    assert env._window is None


def test_invalid_action_is_rejected():
    env = erl_sb3.MOPBSEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected \(4,\), ints in \[0, 8\); got \[0, 1, 8, 0\]"):
        env.step([0, 1, 8, 0])
    with pytest.raises(ValueError, match=r"expected \(4,\), ints in \[0, 8\); got \[0, 1.5, 2, 0\]"):
        env.step([0, 1.5, 2, 0])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
def test_cuda_matches_cpu():
    cpu, gpu = (MOPBSSimulator(make_scenario("paper"), device=d) for d in ("cpu", "cuda"))
    a, b = run_policy(cpu, RelayChainPolicy(cpu), 4)[0], run_policy(gpu, RelayChainPolicy(gpu), 4)[0]
    assert torch.equal(cpu.global_reward(a), gpu.global_reward(b).cpu())


def test_flood_fill_matches_a_breadth_first_search_on_random_swarms():
    from erl_sb3.domains.mopbs.core import reachable

    gen = torch.Generator().manual_seed(0)
    for n in (1, 2, 5, 16):
        pos = (torch.rand(200, n, 2, generator=gen) - 0.5) * 8000.0
        alive = torch.rand(200, n, generator=gen) < 0.8
        got = reachable(pos, alive, torch.zeros(2), 1500.0)
        for b in range(200):
            seen = {i for i in range(n) if alive[b, i] and float(pos[b, i].norm()) <= 1500.0}
            frontier = list(seen)
            while frontier:
                i = frontier.pop()
                for j in range(n):
                    if alive[b, j] and j not in seen and float((pos[b, i] - pos[b, j]).norm()) <= 1500.0:
                        seen.add(j)
                        frontier.append(j)
            assert got[b].nonzero().flatten().tolist() == sorted(seen), (n, b)


def test_the_references_page_script_gives_its_table(doc_blocks, capsys):
    (script,) = doc_blocks("docs/results_pages/references.md")
    exec(compile(script, "references.md", "exec"), {})
    scores = {
        tuple(line.split()[:2]): float(line.split()[2]) for line in capsys.readouterr().out.splitlines()
    }
    assert scores[("paper", "RelayChainPolicy")] == 8.0 and scores[("scale", "RelayChainPolicy")] == 16.0
    assert scores[("paper", "RandomPolicy")] == pytest.approx(3.95, abs=1e-6)
    assert scores[("random_nearest", "NearestTaskChainPolicy")] == pytest.approx(7.58, abs=1e-6)
    assert scores[("random_nearest", "ChainPolicy")] == pytest.approx(7.82, abs=1e-6)
    assert scores[("headings", "ChainPolicy")] == 12.0 and scores[("headings", "RelayChainPolicy")] == 12.0
