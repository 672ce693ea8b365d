"""The benchmark's own checks, at toy sizes (timings are not asserted)."""

import torch

from erl_sb3.bench import bench_naive
from erl_sb3.dqn import MultiHeadDQN
from erl_sb3.dqn.homing import homing_vector
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.envs import MOPBSEnv
from erl_sb3.sim import MOPBSSimulator, make_scenario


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
