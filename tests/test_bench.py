"""The benchmark's own checks, at toy sizes (timings are not asserted)."""

import numpy as np
import pytest
import torch

from erl_sb3.bench import bench_naive
from erl_sb3.domains.mopbs import MOPBSSimulator, make_scenario
from erl_sb3.domains.mopbs.envs import MOPBSEnv
from erl_sb3.domains.mopbs.homing import homing_vector
from erl_sb3.dqn import MultiHeadDQN
from erl_sb3.ea import PopulationEvaluator


def test_homing_policies_survive_the_horizon_and_match_the_naive_loop():
    model = MultiHeadDQN("MlpPolicy", MOPBSEnv(), buffer_size=100)
    vector = homing_vector(model, torch.zeros(4, 2))
    ev = PopulationEvaluator(MOPBSSimulator(make_scenario("paper")), model.q_net).evaluate(
        vector[None], 1, torch.Generator().manual_seed(0), keep_history=True
    )
    assert ev.batch_steps == 100 and ev.fitness.item() == 4.0
    assert ev.final.pos.abs().max() <= 1500  # circling the base
    result = bench_naive(k=3, episodes=2)  # raises if any batched G differs from the naive loop's
    assert result["env_steps"] == 3 * 2 * 100 and result["mean_G"] == 4.0


def test_vector_bench_runs_every_vector_env():
    from erl_sb3.bench import bench_vector

    result = bench_vector(num_envs=4, steps=3)
    assert result["num_envs"] == 4
    assert all(
        result[k] > 0
        for k in ("vector_env_steps_per_s", "sb3_vec_env_steps_per_s", "dummy_vec_env_8_steps_per_s")
    )


def test_generation_breakdown_accounts_for_the_generation():
    from erl_sb3.bench import bench_generation

    result = bench_generation(2, ["ea.population_size=20", "ea.elites=2", "dqn.batch_size=16"])
    parts = result["parts_seconds"]
    assert result["threads"] == 1  # threads=auto
    assert set(parts) == {"population evaluation (without buffer writes)", "buffer writes", "DQN updates",
                          "migrant evaluation", "selection and variation", "checkpoint (1 in 20)"}  # fmt: skip
    assert all(v >= 0 for v in parts.values()) and sum(parts.values()) <= result["seconds_per_generation"]


def test_scaling_point_and_options():
    from erl_sb3.bench import EVALUATION_PARTS, _parse, scaling_point

    point = scaling_point(population=3, episodes=2, agents=6, horizon=10, repeats=1)
    assert point["seconds"] > 0 and point["env_steps_per_s"] > 0 and point["peak_rss_MiB"] > 0
    assert set(point["parts_seconds"]) == set(EVALUATION_PARTS)
    assert _parse(["eval", "threads=2"]) == (["eval"], {"device": "cpu", "threads": 2})
    assert _parse(["scaling", "agents=8,64", "population=1e4,100000"])[1] == {
        "device": "cpu", "threads": "auto", "agents": (8, 64), "population": (10_000, 100_000)
    }  # fmt: skip
    with pytest.raises(ValueError, match="unknown benchmark or option 'evl'"):
        _parse(["evl"])
    for bad in ("agents=0", "agents=8,x", "population=2.5", "population="):
        with pytest.raises(ValueError, match="expected comma-separated integers >= 1"):
            _parse([bad])
    # The learning diagnostic runs only when named, not in a plain `python -m erl_sb3.bench`.
    assert "operators" not in _parse([])[0] and _parse(["operators"])[0] == ["operators"]


def test_evaluation_parts_account_for_the_evaluation_and_leave_the_evaluator_as_it_was():
    from erl_sb3.rewards import make_reward

    from erl_sb3.bench import EVALUATION_PARTS, _population, bench_eval, bench_profile, evaluation_parts

    sc = make_scenario("paper", horizon=10)
    model, pop = _population(3, sc)
    evaluator = PopulationEvaluator(MOPBSSimulator(sc), model.q_net, make_reward("l1"))
    before = evaluator.evaluate(pop, 2, torch.Generator().manual_seed(0), collect=True)
    parts = evaluation_parts(evaluator, pop, 2, collect=True)
    assert set(parts) == set(EVALUATION_PARTS) and all(v >= 0 for v in parts.values())
    assert parts["policy forward"] > 0 and parts["tasks and links"] > 0 and parts["reward labels"] > 0
    assert not {"_act", "_transitions", "step", "settle", "observe", "compute"} & (
        set(vars(evaluator)) | set(vars(evaluator.sim)) | set(vars(evaluator.reward))
    )  # the timing wrappers are gone
    after = evaluator.evaluate(pop, 2, torch.Generator().manual_seed(0), collect=True)
    assert torch.equal(before.scores, after.scores)
    profile = bench_profile(agents=(3,), population=(2,), episodes=1)
    rows = profile["N=3 k=2 E=1"]
    assert all(set(r) == {*EVALUATION_PARTS, "total"} for r in rows.values())
    sizes = bench_eval(population=(2, 3), agents=(3,), episodes=1, repeats=1)
    assert {k.split(" net_arch")[0] for k in sizes} == {"N=3 k=2", "N=3 k=3"}
    assert all(v["env_steps_per_s"] > 0 for v in sizes.values())


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
def test_the_benchmarks_run_on_cuda():
    from erl_sb3.bench import bench_eval

    result = bench_eval(population=(4,), episodes=2, repeats=1, device="cuda")
    assert all(r["env_steps_per_s"] > 0 for r in result.values())


def test_checkpoint_bench_saves_and_loads_a_run():
    from erl_sb3.bench import bench_checkpoint

    result = bench_checkpoint(1, 1, ["ea.population_size=6", "ea.elites=1", "dqn.buffer_size=5000"])
    assert result["transitions"] > 0 and result["MiB"] > 0 and len(result["save_s"]) == 2


def test_learner_bench_times_the_td_step_qfilter_and_generations():
    from erl_sb3.bench import bench_learner

    small = [
        "ea.population_size=12",
        "ea.elites=2",
        "dqn.buffer_size=5000",
        "dqn.batch_size=16",
        "scenario.horizon=20",
        "dqn.compile=false",  # (compiling each arm's shape would take most of the test's time)
    ]
    result = bench_learner(1, td_steps=3, children=2, overrides=small)
    assert result["td_step_ms"] > 0 and result["td_step_eager_ms"] > 0
    assert result["portfolio_td_step_ms"] > 0 and result["qfilter_s"] > 0
    assert result["td3_step_ms"] > 0 and result["td3_step_autograd_ms"] > 0 and result["td3_to_dqn_step"] > 0
    for ratio in ("default_critic_ratio", "default_fast_ratio", "scale_critic_ratio", "scale_fast_ratio"):
        assert result[ratio] > 0
    assert set(result["buffer_first_touch_s"]) == {
        "default_critic",
        "default_fast",
        "scale_critic",
        "scale_fast",
    }


def test_experiment_arm_is_the_cells_own_settings():
    from erl_sb3.bench import experiment_arm
    from erl_sb3.config import compose

    cfg = compose(experiment_arm("scale_critic_wall", "merl_critic_fast"))
    # The experiment's train keys and the method's own, as its cells run.
    assert cfg["scenario"]["n_agents"] == 8 and cfg["ea"]["init"] == "default" and not cfg["dqn"]["heading"]
    assert cfg["dqn"]["replay_ratio"] == 0.01 and cfg["merl"]["distill_steps"] == 10


def test_touching_the_buffer_leaves_its_rows_as_they_were():
    from gymnasium import spaces

    from erl_sb3.bench import _touch_buffer
    from erl_sb3.dqn.buffers import MultiAgentReplayBuffer

    buffer = MultiAgentReplayBuffer(10, spaces.Box(-1, 1, (3,)), spaces.MultiDiscrete([8, 8]), device="cpu")
    obs = np.arange(12, dtype=np.float32).reshape(4, 3)
    buffer.extend_batch(
        obs, np.ones((4, 2)), obs + 1, np.ones((4, 2)), np.zeros((4, 2), bool), np.ones((4, 2), bool)
    )
    before = {
        key: rows.clone() for key, rows in buffer.state_dict()["rows"].items()
    }  # the views would follow
    assert _touch_buffer(buffer) >= 0
    after = buffer.state_dict()
    assert after["pos"] == 4 and not after["full"]
    for key, rows in before.items():  # returns not given are nan
        torch.testing.assert_close(after["rows"][key], rows, rtol=0, atol=0, equal_nan=True, msg=key)
