"""Reward formulas against hand computations, plugin discovery through real metadata, every error."""

import math
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from erl_sb3.rewards import (
    L1Reward,
    RewardError,
    RewardFunction,
    RewardPluginError,
    available_rewards,
    load_reward_class,
    make_reward,
)

import erl_sb3
from erl_sb3.config import compose
from erl_sb3.domains.mopbs import MOPBSSimulator, MOPBSState, make_scenario
from erl_sb3.utils.config_files import config_dir

pytestmark = pytest.mark.filterwarnings("ignore:every task lies within comm_range")


def sim_and_state(pos, alive, tasks=((30000.0, 0.0),), done=None, comm_range=20000.0, t=1, horizon=100):
    sim = MOPBSSimulator(
        make_scenario(
            "paper", tasks=[list(x) for x in tasks], n_agents=len(pos), comm_range=comm_range, horizon=horizon
        )
    )
    done = done if done is not None else [False] * len(tasks)
    state = MOPBSState(
        torch.tensor([pos], dtype=torch.float32),
        torch.tensor([alive]),
        torch.tensor([done]),
        torch.tensor([tasks], dtype=torch.float32),
        t,
    )
    return sim, state


def call(reward, sim, state, prev=None):
    prev = prev if prev is not None else state
    return reward(sim, prev, torch.zeros_like(state.alive, dtype=torch.long), state)[0].tolist()


def test_l1_nearest_other_alive_agent_and_base_when_alone():
    sim, s = sim_and_state(
        [[0.0, 0.0], [15000.0, 0.0], [15000.0, 6000.0], [100.0, 100.0]], [True, True, True, False]
    )
    r = call(L1Reward(), sim, s)
    g = lambda d: math.exp(-((d - 15000.0) ** 2) / (2 * 3000.0**2))  # noqa: E731
    # Agent 0: nearest alive other is agent 1 at 15000 (dead agent 3 at 141 does not count).
    assert r[0] == pytest.approx(g(15000.0))
    assert r[1] == pytest.approx(g(6000.0)) and r[2] == pytest.approx(g(6000.0))
    assert r[3] == 0.0  # dead
    sim, s = sim_and_state([[9000.0, 12000.0], [0.0, 0.0]], [True, False])
    assert call(L1Reward(dist_opt=12000.0, scale=1000.0), sim, s)[0] == pytest.approx(
        math.exp(-((15000.0 - 12000.0) ** 2) / (2 * 1000.0**2))
    )


def test_l2_nearest_incomplete_task_and_zero_when_all_done():
    tasks = ((10000.0, 0.0), (0.0, 3000.0))
    sim, s = sim_and_state([[0.0, 0.0], [10000.0, 1000.0]], [True, True], tasks=tasks, done=[False, True])
    r = call(make_reward("l2"), sim, s)
    assert r[0] == pytest.approx(math.exp(-10000.0 / 10000.0))  # the done task at 3000 is ignored
    assert r[1] == pytest.approx(math.exp(-1000.0 / 10000.0))
    sim, s = sim_and_state([[0.0, 0.0]], [True], tasks=tasks, done=[True, True])
    assert call(make_reward("l2"), sim, s) == [0.0]


def test_mix_is_the_weighted_sum_of_l1_and_l2():
    tasks = ((10000.0, 0.0),)
    sim, s = sim_and_state([[0.0, 0.0], [12000.0, 0.0]], [True, True], tasks=tasks)
    mix = make_reward({"name": "mix", "l1_weight": 0.5, "l2_weight": 2.0, "dist_opt": 10000.0})
    l1 = call(L1Reward(dist_opt=10000.0), sim, s)
    l2 = call(make_reward("l2"), sim, s)
    assert call(mix, sim, s) == pytest.approx([0.5 * a + 2.0 * b for a, b in zip(l1, l2, strict=True)])


def test_global_reward_only_on_the_last_step():
    sim, s = sim_and_state([[0.0, 0.0], [1.0, 0.0]], [True, False], done=[True], t=50)
    assert call(make_reward("global"), sim, s) == [0.0, 0.0]
    s = s._replace(t=100)
    assert call(make_reward("global"), sim, s) == [2.0, 0.0]  # G = 1 task + 1 alive; the dead get 0


def test_difference_reward_on_a_relay_chain():
    # base -- relay (agent 0, 15000) -- tip (agent 1, at the task 30000); agent 2 idles at the base.
    tasks = ((30000.0, 0.0),)
    pos = [[15000.0, 0.0], [30000.0, 0.0], [0.0, 0.0]]
    sim, s = sim_and_state(pos, [True, True, True], tasks=tasks, done=[True])
    prev = s._replace(done_tasks=torch.tensor([[False]]), t=0)
    r = call(make_reward("difference"), sim, s, prev)
    # Removing the relay kills the tip: D_relay = 1 (itself) + 1 (the tip).
    # Removing the tip loses the task it alone completed this step: D_tip = 1 + 1.
    # Removing the idle agent loses only itself.
    assert r == [2.0, 2.0, 1.0]
    # A task done in an earlier step is not credited again.
    r = call(make_reward("difference"), sim, s, s._replace(t=0))
    assert r == [2.0, 1.0, 1.0]


def test_team_events_credits_each_move_with_the_events_it_makes_happen():
    # base -- relay (agent 0, 15000, still) -- tip (agent 1) steps onto the task; agent 2 idles at the base.
    tasks = ((30000.0, 0.0),)
    sim, s = sim_and_state(
        [[15000.0, 0.0], [30000.0, 0.0], [0.0, 0.0]], [True, True, True], tasks=tasks, done=[True]
    )
    prev = s._replace(
        pos=torch.tensor([[[15000.0, 0.0], [28000.0, 0.0], [0.0, 0.0]]]), done_tasks=torch.tensor([[False]])
    )
    assert call(make_reward("team_events"), sim, s, prev) == [0.0, 1.0, 0.0]  # the tip's move did the task
    # The relay walks in to 9000: the tip, 21000 away, is lost, and the relay pays for it.
    lost = s._replace(
        pos=torch.tensor([[[9000.0, 0.0], [30000.0, 0.0], [0.0, 0.0]]]),
        alive=torch.tensor([[True, False, True]]),
    )
    assert call(make_reward("team_events"), sim, lost, s) == [-1.0, 0.0, 0.0]
    # A lone agent walking out of range loses itself; a move that changes nothing of G pays 0.
    sim, s = sim_and_state([[20500.0, 0.0], [100.0, 0.0]], [False, True])
    prev = s._replace(pos=torch.tensor([[[19500.0, 0.0], [0.0, 0.0]]]), alive=torch.tensor([[True, True]]))
    assert call(make_reward("team_events"), sim, s, prev) == [-1.0, 0.0]


def test_team_events_sums_to_g_when_one_mover_makes_each_event_and_pays_nothing_for_joint_ones():
    """Over an episode the agents' rewards sum to G - N for the relay chains (each task done by one
    tip, no loss), where the relays' own moves never decide an event (0 each); the nearest-task
    chains' tips reach their tasks together, an event no single move makes: they get 0."""
    from erl_sb3.domains.mopbs.scripted import NearestTaskChainPolicy, RelayChainPolicy, run_policy

    reward = make_reward("team_events")
    for scenario, policy, expected in (("paper", RelayChainPolicy, None), ("scale", RelayChainPolicy, None),
                                       ("paper", NearestTaskChainPolicy, 0.0)):  # fmt: skip
        sim = MOPBSSimulator(make_scenario(scenario))
        final, history = run_policy(sim, policy(sim), 8, seed=0)
        total = sum(reward(sim, a, None, b) for a, b in zip(history, history[1:], strict=False))
        g_minus_n = sim.global_reward(final) - sim.n_agents
        assert torch.equal(
            total.sum(-1), g_minus_n if expected is None else torch.full_like(g_minus_n, expected)
        )
        if policy is RelayChainPolicy:
            assert (total[:, 1::2] == 0).all() and (total[:, 0::2] == 2).all()  # each tip does two tasks


def test_dead_agents_get_zero_whatever_the_plugin_returns():
    class Ones(RewardFunction):
        def compute(self, sim, prev, actions, state):
            return torch.ones(state.alive.shape)

    sim, s = sim_and_state([[0.0, 0.0], [1.0, 0.0]], [True, False])
    assert call(Ones(), sim, s) == [1.0, 0.0]


def test_plugin_configs_equal_plugin_defaults():
    for path in sorted((config_dir() / "reward").glob("*.yaml")):
        data = yaml.safe_load(path.read_text())
        name = data.pop("name")
        assert name == path.stem
        cls = load_reward_class(name)
        assert data == {k: p.default for k, p in cls.params.items()}, path


def test_make_reward_accepts_names_mappings_classes_instances_and_paths():
    assert isinstance(make_reward("l1"), L1Reward)
    r = make_reward({"name": "l1", "dist_opt": 12000})
    assert r.dist_opt == 12000.0 and r.scale == 3000.0
    assert make_reward("erl_sb3.rewards.builtin:L2Reward").distance_scalar == 10000.0
    inst = L1Reward(scale=10.0)
    assert make_reward(inst) is inst and isinstance(make_reward(L1Reward), L1Reward)
    env = erl_sb3.MOPBSEnv(reward={"name": "l2", "distance_scalar": 5000.0})
    assert env.reward_fn.distance_scalar == 5000.0


def test_unknown_name_lists_the_available_ones():
    with pytest.raises(
        RewardPluginError,
        match=r"unknown reward 'l3'.*\['difference', 'env', 'events', 'global', 'l1', 'l2', 'mix', 'none'",
    ):
        make_reward("l3")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (
            {"dist_opt": "far"},
            TypeError,
            r"dist_opt='far' has the wrong type: expected a float in \[0.0, None\]",
        ),
        ({"dist_opt": -1.0}, ValueError, r"dist_opt=-1.0 is out of bounds"),
        ({"scale": 0.0}, ValueError, r"scale=0.0 is out of bounds: expected a float in \[1e-06, None\]"),
        ({"dist_opt": float("nan")}, ValueError, r"out of bounds"),
        ({"dist": 1.0}, KeyError, r"unknown key 'dist'.*Did you mean 'dist_opt'"),
    ],
)
def test_bad_parameters(kwargs, error, match):
    with pytest.raises(error, match=match):
        make_reward({"name": "l1", **kwargs})


def write_distribution(root: Path, dist: str, module: str, source: str, entry_points: dict[str, str]) -> None:
    """A real installed distribution: ``<dist>.dist-info`` with METADATA and entry_points.txt."""
    (root / f"{module}.py").write_text(textwrap.dedent(source))
    info = root / f"{dist.replace('-', '_')}-1.0.dist-info"  # the wheel spec's folder name
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
    lines = "\n".join(f"{k} = {v}" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[erl_sb3.rewards]\n{lines}\n")


@pytest.fixture
def site(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in [m for m in sys.modules if m.startswith("thirdparty_")]:
        del sys.modules[name]


PLUGIN = """
import torch
from erl_sb3.rewards import Param, RewardFunction

class Stay(RewardFunction):
    name = "stay"
    params = {"weight": Param(2.0, low=0.0, tune=(0.1, 10.0), log=True)}

    def compute(self, sim, prev, actions, state):
        return self.weight * (state.pos - sim.base).norm(dim=-1) / sim.scenario.comm_range

class NaN(RewardFunction):
    def compute(self, sim, prev, actions, state):
        return torch.full(state.alive.shape, float("nan"))

class WrongShape(RewardFunction):
    def compute(self, sim, prev, actions, state):
        return torch.zeros(state.alive.shape[0])

class Ints(RewardFunction):
    def compute(self, sim, prev, actions, state):
        return torch.zeros(state.alive.shape, dtype=torch.long)
"""


def test_third_party_plugin_discovered_through_entry_points(site):
    write_distribution(site, "thirdparty-stay", "thirdparty_stay", PLUGIN, {"stay": "thirdparty_stay:Stay"})
    assert "stay" in available_rewards()
    env = erl_sb3.MOPBSEnv(reward={"name": "stay", "weight": 4.0})
    env.reset(seed=0)
    _, _, _, _, info = env.step([0, 0, 0, 0])
    np.testing.assert_allclose(info["agent_rewards"], [4.0 * 1000 / 20000] * 4, rtol=1e-6)
    with pytest.raises(ValueError, match=r"weight=-1.0 is out of bounds"):
        make_reward({"name": "stay", "weight": -1})


def test_broken_plugin_is_named_and_the_others_still_work(site):
    write_distribution(
        site,
        "thirdparty-broken",
        "thirdparty_broken",
        "import not_a_module_xyz\n",
        {"broken": "thirdparty_broken:X"},
    )
    with pytest.raises(
        RewardPluginError, match=r"'broken'.*thirdparty-broken.*failed to import.*not_a_module_xyz"
    ):
        make_reward("broken")
    assert isinstance(make_reward("l1"), L1Reward)


def test_two_plugins_with_one_name_are_reported(site):
    write_distribution(site, "thirdparty-a", "thirdparty_a", PLUGIN, {"twin": "thirdparty_a:Stay"})
    write_distribution(site, "thirdparty-b", "thirdparty_b", PLUGIN, {"twin": "thirdparty_b:Stay"})
    with pytest.raises(
        RewardPluginError, match=r"'twin' is registered more than once.*thirdparty-a.*thirdparty-b"
    ):
        make_reward("twin")
    assert make_reward("thirdparty-b:twin").plugin_name == "stay"  # each stays reachable by distribution


def test_a_plugin_reusing_a_builtin_name_leaves_the_builtin_in_place(site):
    write_distribution(site, "thirdparty-l1", "thirdparty_l1", PLUGIN, {"l1": "thirdparty_l1:Stay"})
    with pytest.warns(
        UserWarning, match=r"'l1' is also registered.*the built-in is used.*'thirdparty-l1:l1'"
    ):
        assert isinstance(make_reward("l1"), L1Reward)
    assert make_reward({"name": "thirdparty-l1:l1", "weight": 3.0}).weight == 3.0
    assert compose(["reward=thirdparty-l1:l1"])["reward"] == {"name": "thirdparty-l1:l1", "weight": 2.0}


def test_entry_point_that_is_not_a_reward_class(site):
    write_distribution(site, "thirdparty-odd", "thirdparty_odd", "X = 3\n", {"odd": "thirdparty_odd:X"})
    with pytest.raises(RewardPluginError, match="not a RewardFunction subclass"):
        make_reward("odd")


@pytest.mark.parametrize(
    ("cls", "match"),
    [
        ("NaN", r"reward 'NaN' at step 1 returned non-finite values \[nan"),
        ("WrongShape", r"reward 'WrongShape' at step 1 returned shape \(1,\), expected \(B, N\) = \(1, 4\)"),
        ("Ints", r"reward 'Ints' at step 1 returned dtype torch.int64, expected floating"),
    ],
)
def test_bad_plugin_output_fails_naming_plugin_step_and_values(site, cls, match):
    write_distribution(site, "thirdparty-bad", "thirdparty_bad", PLUGIN, {})
    env = erl_sb3.MOPBSEnv(reward=f"thirdparty_bad:{cls}")
    env.reset(seed=0)
    with pytest.raises(RewardError, match=match):
        env.step([0, 0, 0, 0])


def test_output_checks_run_on_first_calls_and_always_in_debug_mode(site, monkeypatch):
    class LateNaN(RewardFunction):
        def compute(self, sim, prev, actions, state):
            value = float("nan") if state.t > 5 else 0.0
            return torch.full(state.alive.shape, value)

    env = erl_sb3.MOPBSEnv(reward=LateNaN())
    env.reset(seed=0)
    for _ in range(8):  # unchecked after the first calls: the hot path stays cheap
        env.step([0, 0, 0, 0])
    env = erl_sb3.MOPBSEnv(reward=LateNaN(debug=True))
    env.reset(seed=0)
    with pytest.raises(RewardError, match="at step 6"):
        for _ in range(8):
            env.step([0, 0, 0, 0])
    monkeypatch.setenv("ERL_SB3_DEBUG_REWARDS", "1")
    assert LateNaN().debug


def test_plain_callable_reward_is_checked():
    env = erl_sb3.MOPBSEnv(reward=lambda sim, prev, actions, state: torch.ones(3))
    env.reset(seed=0)
    with pytest.raises(RewardError, match=r"'<lambda>'.*shape \(3,\)"):
        env.step([0, 0, 0, 0])


def test_a_late_wrong_shape_is_caught_even_after_the_checked_calls():
    class LateColumn(RewardFunction):
        def compute(self, sim, prev, actions, state):
            n = 1 if state.t > 5 else state.alive.shape[1]  # (B, 1) would broadcast to every agent
            return torch.zeros(state.alive.shape[0], n)

    env = erl_sb3.MOPBSEnv(reward=LateColumn())
    env.reset(seed=0)
    with pytest.raises(RewardError, match=r"at step 6 returned shape \(1, 1\), expected \(B, N\) = \(1, 4\)"):
        for _ in range(8):
            env.step([0, 0, 0, 0])


FUNCTION_PLUGIN = """
import torch

def near_base(sim, prev, actions, state):
    return ((state.pos - sim.base).norm(dim=-1) < 5000).to(torch.float32)
"""


def test_a_plain_function_reward_from_the_command_line(site, tmp_path, capsys):
    from erl_sb3.train import main

    write_distribution(site, "thirdparty-fn", "thirdparty_fn", FUNCTION_PLUGIN, {})
    assert main(["print_config=true", "reward=thirdparty_fn:near_base"]) == 0
    assert "name: thirdparty_fn:near_base" in capsys.readouterr().out
    reward = make_reward({"name": "thirdparty_fn:near_base"})
    env = erl_sb3.MOPBSEnv(reward=reward)
    env.reset(seed=0)
    _, r, *_ = env.step([0, 0, 0, 0])
    assert r == 4.0  # every agent still near the base after one step


def test_the_rewards_command_lists_every_reward_with_its_parameters(capsys, site):
    from erl_sb3.rewards.__main__ import main as rewards_main

    write_distribution(site, "thirdparty-stay", "thirdparty_stay", PLUGIN, {"stay": "thirdparty_stay:Stay"})
    assert rewards_main([]) == 0
    out = capsys.readouterr().out
    for name in ["l1", "l2", "mix", "none", "global", "difference", "events", "team_events", "stay"]:
        assert f"\n{name}: " in f"\n{out}"
    assert "dist_opt = 15000.0 (float in [0.0, None], tuned in [2000.0, 20000.0])" in out
    assert "weight = 2.0 (float in [0.0, None], tuned in [0.1, 10.0] (log))" in out
    assert "thirdparty_stay:Stay (thirdparty-stay)" in out
    assert "the env's scalar reward: G once, on the last step" in out
    assert rewards_main(["nope"]) == 2


@pytest.mark.filterwarnings("ignore:every task lies within comm_range")
def test_events_pay_a_task_and_a_loss_and_sum_to_g_minus_n():
    # One agent walks east: completes the task at 2000 on step 2, is lost at 3000 on step 3.
    scenario = make_scenario({"tasks": [[2000.0, 0.0]], "n_agents": 1, "comm_range": 2000.0, "speed": 1000.0,
                              "task_radius": 500.0, "horizon": 5})  # fmt: skip
    env = erl_sb3.MOPBSEnv(scenario=scenario, reward="events")
    env.reset(seed=0)
    steps = [env.step([0]) for _ in range(3)]
    assert [float(info["agent_rewards"][0]) for *_, info in steps] == [
        0.0,
        1.0,
        -1.0,
    ]  # paid on its death step
    assert sum(r for _, r, *_ in steps) == steps[-1][-1]["global_reward"] - 1 == 0  # G - N
    weighted = erl_sb3.MOPBSEnv(
        scenario=scenario, reward={"name": "events", "task_reward": 3.0, "loss_penalty": 0.5}
    )
    weighted.reset(seed=0)
    assert [float(weighted.step([0])[-1]["agent_rewards"][0]) for _ in range(3)] == [0.0, 3.0, -0.5]
    with pytest.raises(ValueError, match="loss_penalty=-1.0 is out of bounds"):
        make_reward({"name": "events", "loss_penalty": -1.0})


def test_events_sum_to_g_minus_n_on_random_play():
    sim = MOPBSSimulator(make_scenario("random"))
    reward = make_reward("events")
    state, total = sim.reset(64, seed=0), torch.zeros(64)
    gen = torch.Generator().manual_seed(0)
    while not sim.truncated(state) and bool(state.alive.any()):
        nxt = sim.step(state, torch.randint(8, state.alive.shape, generator=gen))
        total += reward(sim, state, None, nxt).sum(-1)
        state = nxt
    # Random agents seldom reach a task together; where none did, the sum is exactly G - N.
    assert (total == sim.global_reward(state) - 4).float().mean() > 0.9


def test_events_label_a_batch_as_they_label_each_episode_alone():
    # Only the episodes that complete a task on a step are asked who stood at it: a batch where
    # several do on one step gets, row for row, what each episode alone gets.
    sim = MOPBSSimulator(
        make_scenario("random", task_radius=2000.0, random_tasks={"n_tasks": 4, "radius": [3000.0, 8000.0]})
    )
    reward = make_reward("events")
    state, gen, several = sim.reset(64, seed=0), torch.Generator().manual_seed(0), 0
    while not sim.truncated(state) and bool(state.alive.any()):
        nxt = sim.step(state, torch.randint(8, state.alive.shape, generator=gen))
        several += int((nxt.done_tasks & ~state.done_tasks).any(-1).sum() >= 2)
        alone = [reward(sim, MOPBSState(*(x[i : i + 1] for x in state[:4]), state.t), None,
                        MOPBSState(*(x[i : i + 1] for x in nxt[:4]), nxt.t)) for i in range(64)]  # fmt: skip
        assert torch.equal(reward(sim, state, None, nxt), torch.cat(alone))
        state = nxt
    assert several >= 3  # steps where two or more episodes completed a task
