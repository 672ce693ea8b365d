"""The native vector envs: Gymnasium's VectorEnv (make_vec) and SB3's VecEnv, against the single env."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import erl_sb3
from erl_sb3 import MOPBSEnv, MOPBSVecEnv, MOPBSVectorEnv, MultiHeadDQN


def masked(info, key, n):
    mask = info.get(f"_{key}", np.zeros(n, bool))
    return mask, info[key][mask] if mask.any() else None


@pytest.mark.parametrize("scenario", ["paper", "random", "current"])
def test_make_vec_matches_sync_vector_env_step_for_step(scenario):
    n = 4
    ours = gym.make_vec(
        erl_sb3.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", scenario=scenario, reward="l2"
    )
    sync = gym.make_vec(erl_sb3.ENV_ID, num_envs=n, vectorization_mode="sync", scenario=scenario, reward="l2")
    assert (
        isinstance(ours.unwrapped, MOPBSVectorEnv)
        and ours.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    )
    assert ours.observation_space == sync.observation_space and ours.action_space == sync.action_space
    assert ours.single_observation_space == sync.single_observation_space
    obs, _ = ours.reset(seed=3)
    np.testing.assert_array_equal(obs, sync.reset(seed=3)[0])
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(250):  # more than two horizons: every row restarts at least twice
        actions = rng.integers(0, 8, size=(n, 4))
        mine, theirs = ours.step(actions), sync.step(actions)
        assert mine[0] in ours.observation_space and mine[0].dtype == np.float32
        for a, b in zip(mine[:4], theirs[:4], strict=True):
            np.testing.assert_array_equal(a, b)
        for key in (
            "global_reward",
            "tasks_completed",
            "agents_alive",
            "agent_rewards",
            "alive",
            "prev_alive",
        ):
            (m1, v1), (m2, v2) = masked(mine[4], key, n), masked(theirs[4], key, n)
            np.testing.assert_array_equal(m1, m2)
            if v2 is not None:
                np.testing.assert_array_equal(v1, v2)
        ended += int((mine[2] | mine[3]).sum())
    assert ended >= 2 * n


def test_same_step_autoreset_returns_the_new_episode_and_the_final_observation():
    env = MOPBSVectorEnv(3, autoreset_mode="SameStep")
    single = MOPBSEnv()
    env.reset(seed=0)
    single.reset(seed=0)
    for t in range(100):  # east and west in turn: everyone stays connected until the horizon
        move = 4 * (t % 2)
        obs, reward, term, trunc, info = env.step(np.full((3, 4), move))
        last, g, *_ = single.step([move] * 4)
    assert trunc.all() and info["_final_obs"].all()
    np.testing.assert_array_equal(info["final_obs"][0], last)
    np.testing.assert_array_equal(obs[0], single.reset()[0])  # already the next episode's start
    assert reward[0] == g == info["global_reward"][0]  # the episode's return is G, paid at its end


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="num_envs=0 is invalid"):
        MOPBSVectorEnv(0)
    env = MOPBSVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions of shape \(4,\) are invalid: expected \(2, 4\)"):
        env.step(np.zeros(4, dtype=np.int64))
    with pytest.raises(ValueError, match="Disabled is not supported"):
        MOPBSVectorEnv(2, autoreset_mode="Disabled")


@pytest.mark.parametrize("scenario", ["paper", "random"])
def test_sb3_vec_env_matches_dummy_vec_env(scenario):
    ours = MOPBSVecEnv(3, scenario=scenario, reward="l2")
    ref = DummyVecEnv([lambda: MOPBSEnv(scenario=scenario, reward="l2")] * 3)
    ours.seed(5)
    ref.seed(5)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(1)
    for _ in range(250):
        actions = rng.integers(0, 8, size=(3, 4))
        mine, theirs = ours.step(actions), ref.step(actions)
        for a, b in zip(mine[:3], theirs[:3], strict=True):
            np.testing.assert_array_equal(a, b)
        for m, r in zip(mine[3], theirs[3], strict=True):
            assert set(r) <= set(m)
            for key in r:
                np.testing.assert_array_equal(m[key], r[key])


def test_multihead_dqn_and_ppo_learn_on_the_batched_vec_env():
    dqn = MultiHeadDQN("MlpPolicy", VecMonitor(MOPBSVecEnv(16, reward="l2")), learning_starts=64,
                       train_trunk=True, buffer_size=5000, batch_size=32, seed=0)  # fmt: skip
    dqn.learn(1024)
    assert dqn.num_timesteps == 1024 and dqn.replay_buffer.size() == 1024 // 16
    assert dqn.replay_buffer.rewards[: dqn.replay_buffer.size()].any()  # per-agent L2 rewards reached it
    ppo = PPO("MlpPolicy", VecMonitor(MOPBSVecEnv(8)), n_steps=128, batch_size=256, n_epochs=1, seed=0)
    ppo.learn(2048)
    assert ppo.num_timesteps == 2048
    assert [ep["r"] for ep in ppo.ep_info_buffer] and all(
        ep["r"] == int(ep["r"]) for ep in ppo.ep_info_buffer
    )


def test_the_readme_vector_env_example_runs(doc_blocks):
    (example,) = doc_blocks("docs/guide/envs.md")
    namespace = {}
    small = example.replace("100_000", "2048").replace("n_steps=128", "n_steps=32")  # one short rollout
    exec(compile(small, "envs.md", "exec"), namespace)
    assert namespace["obs"].shape == (1024, 12) and namespace["reward"].shape == (1024,)
    assert namespace["model"].num_timesteps >= 2048
