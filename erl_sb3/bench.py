"""Benchmarks: ``python -m erl_sb3.bench [buffer] [eval] [naive] [generation] [scaling] [vector]``
(all by default).

* buffer: memory of 1e6 paper-scenario transitions in the MultiAgentReplayBuffer (array bytes and
  the process's resident-memory growth while filling it).
* eval: env-steps per second of the batched population evaluation (population 50 x 10 episodes x
  100 steps by default), with and without collecting transitions, for the default network (linear
  heads) and the paper's [64, 64] trunk.
* naive: the same policies run one by one through the Gymnasium env with ``model.predict``; checks
  that every G is identical and reports the speed-up.
* generation: seconds per MERL generation of the default train config.
* scaling: evaluation seconds as population, episodes and agents grow; peak memory.
* vector: env-steps per second through the native Gymnasium VectorEnv and SB3 VecEnv at B = 1024
  (random actions), against SB3's DummyVecEnv of 8 single envs.
"""

from __future__ import annotations

import resource
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from erl_sb3.dqn import MultiAgentReplayBuffer, MultiHeadDQN
from erl_sb3.dqn.homing import homing_vector
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.envs import MOPBSEnv
from erl_sb3.rewards import make_reward
from erl_sb3.sim import MOPBSSimulator, make_scenario
from erl_sb3.utils.cli import run_cli


def _rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def bench_buffer(n: int = 1_000_000) -> dict[str, float]:
    env = MOPBSEnv()
    before = _rss_mib()
    buf = MultiAgentReplayBuffer(n, env.observation_space, env.action_space, device="cpu")
    chunk = 100_000
    rng = np.random.default_rng(0)
    for _ in range(n // chunk):
        obs = rng.random((chunk, 12), dtype=np.float32)
        buf.extend_batch(obs, rng.integers(0, 8, (chunk, 4)), obs, rng.random((chunk, 4), dtype=np.float32),
                         rng.random((chunk, 4)) < 0.1, rng.random((chunk, 4)) < 0.9)  # fmt: skip
    del obs
    return {"transitions": n, "array_MiB": buf.nbytes / 2**20, "rss_growth_MiB": _rss_mib() - before}


PAPER_TRUNK = [64, 64]


def default_net_arch() -> list[int]:
    """The trunk of the default train config (``dqn.net_arch``)."""
    from erl_sb3.config import compose

    return list(compose([])["dqn"]["net_arch"])


def _population(
    k: int, scenario: str, net_arch: list[int] | None = None, seed: int = 0
) -> tuple[MultiHeadDQN, torch.Tensor]:
    """k policies of the ``net_arch`` network (default: the train config's) that keep every agent
    alive for the whole horizon, each circling its own points inside the comm range, so the batched
    and naive loops both run every step."""
    torch.manual_seed(seed)
    arch = default_net_arch() if net_arch is None else net_arch
    model = MultiHeadDQN(
        "MlpPolicy", MOPBSEnv(scenario=scenario), buffer_size=1000, policy_kwargs={"net_arch": arch}
    )
    n = len(model.q_net.heads)
    targets = (torch.rand(k, n, 2) - 0.5) * (2 * 0.4 * 20000 / 30000)  # within 40% of comm range
    return model, torch.stack([homing_vector(model, t) for t in targets])


def bench_eval(
    k: int = 50, episodes: int = 10, repeats: int = 5, scenario: str = "paper"
) -> dict[str, dict[str, float]]:
    """Seconds and env-steps per second of one batched evaluation, with and without collecting
    transitions, for the default network and for the paper's [64, 64] trunk."""
    sim = MOPBSSimulator(make_scenario(scenario, horizon=100))
    out = {}
    for arch in (default_net_arch(), PAPER_TRUNK):
        model, pop = _population(k, scenario, arch)
        evaluator = PopulationEvaluator(sim, model.q_net, make_reward("l1"))
        for collect in (False, True):
            seconds, batch_steps = _timed(evaluator, pop, episodes, repeats, collect)
            # Every batch step simulates all k x E episodes (the batch runs in lock-step).
            out[f"net_arch={arch} {'collect' if collect else 'no_collect'}"] = {
                "seconds": seconds,
                "env_steps_per_s": k * episodes * batch_steps / seconds,
            }
    return out


def _timed(
    evaluator: PopulationEvaluator, pop: torch.Tensor, episodes: int, repeats: int, collect: bool
) -> tuple[float, int]:
    """Mean seconds of one evaluation over ``repeats`` (after a warm-up), and its batch steps."""
    gen = torch.Generator().manual_seed(0)
    evaluator.evaluate(pop, episodes, gen, collect=collect)  # warm-up
    t, steps = time.perf_counter(), 0
    for _ in range(repeats):
        steps += evaluator.evaluate(pop, episodes, gen, collect=collect).batch_steps
    return (time.perf_counter() - t) / repeats, steps // repeats


def bench_naive(k: int = 50, episodes: int = 10, scenario: str = "paper") -> dict[str, float]:
    model, pop = _population(k, scenario)
    sim = MOPBSSimulator(make_scenario(scenario))
    evaluator = PopulationEvaluator(sim, model.q_net)
    evaluator.evaluate(pop, episodes, torch.Generator().manual_seed(0))  # warm-up
    t = time.perf_counter()
    batched = evaluator.evaluate(pop, episodes, torch.Generator().manual_seed(0)).episode_fitness
    t_batched = time.perf_counter() - t
    env = MOPBSEnv(scenario=scenario)
    naive, t, steps = [], time.perf_counter(), 0
    for vector in pop:
        model.vector_to_parameters(vector)
        scores = []
        for e in range(episodes):
            obs, _ = env.reset(seed=e)
            while True:
                action, _ = model.predict(obs, deterministic=True)
                obs, _, term, trunc, info = env.step(action)
                steps += 1
                if term or trunc:
                    break
            scores.append(float(info["global_reward"]))
        naive.append(scores)
    t_naive = time.perf_counter() - t
    if naive != batched.tolist():
        raise AssertionError(f"batched G {batched.tolist()} != naive G {naive}")
    return {"policies": k, "episodes": episodes, "env_steps": steps, "mean_G": float(batched.mean()),
            "naive_seconds": t_naive, "batched_seconds": t_batched, "speedup": t_naive / t_batched}  # fmt: skip


def bench_generation(generations: int = 5) -> dict[str, float]:
    import tempfile

    from erl_sb3.train import parse_cli, train

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = train(
            parse_cli([f"runs_dir={tmp}", "name=bench", f"generations={generations}", "progress=false"])
        )
        import csv

        with open(run_dir / "metrics.csv") as f:
            secs = [float(r["generation_seconds"]) for r in csv.DictReader(f)]
    return {"generations": generations, "seconds_per_generation": float(np.median(secs))}


def bench_scaling(repeats: int = 3) -> dict[str, Any]:
    """Seconds per batched evaluation (100 steps) as population, episodes and agents grow, and the
    process's peak resident memory afterwards."""
    out: dict[str, Any] = {}
    for scenario, k, episodes in [("paper", 10, 10), ("paper", 50, 10), ("paper", 200, 10), ("paper", 2000, 1),
                                  ("paper", 50, 1), ("paper", 50, 50), ("scale", 50, 10)]:  # fmt: skip
        model, pop = _population(k, scenario)
        sim = MOPBSSimulator(make_scenario(scenario))
        evaluator = PopulationEvaluator(sim, model.q_net, make_reward("l1"))
        seconds, _ = _timed(evaluator, pop, episodes, repeats, collect=True)
        out[f"{scenario} k={k} E={episodes}"] = round(seconds, 4)
    out["peak_rss_MiB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def bench_vector(num_envs: int = 1024, steps: int = 200, scenario: str = "paper") -> dict[str, float]:
    """Env-steps per second through the Gymnasium ``VectorEnv`` (``make_vec`` with
    ``vector_entry_point``) and SB3's ``VecEnv`` adapter at ``num_envs``, with random actions drawn
    each step by the action space, against SB3's ``DummyVecEnv`` of 8 single envs."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from erl_sb3 import ENV_ID, MOPBSVecEnv

    def rate(step, space, n: int, count: int) -> float:
        space.seed(0)
        step(space.sample())  # warm-up
        t = time.perf_counter()
        for _ in range(count):
            step(space.sample())
        return n * count / (time.perf_counter() - t)

    vector = gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", scenario=scenario
    )
    vector.reset(seed=0)
    sb3 = MOPBSVecEnv(num_envs, scenario=scenario)
    sb3.reset()
    dummy = DummyVecEnv([lambda: MOPBSEnv(scenario=scenario)] * 8)
    dummy.reset()
    sb3_space = gym.spaces.MultiDiscrete(np.tile(sb3.action_space.nvec, (num_envs, 1)))
    dummy_space = gym.spaces.MultiDiscrete(np.tile(dummy.action_space.nvec, (8, 1)))
    return {
        "num_envs": num_envs,
        "vector_env_steps_per_s": rate(vector.step, vector.action_space, num_envs, steps),
        "sb3_vec_env_steps_per_s": rate(sb3.step, sb3_space, num_envs, steps),
        "dummy_vec_env_8_steps_per_s": rate(dummy.step, dummy_space, 8, steps),
    }


BENCHES = {
    "buffer": bench_buffer,
    "eval": bench_eval,
    "naive": bench_naive,
    "generation": bench_generation,
    "scaling": bench_scaling,
    "vector": bench_vector,
}


def _parse(argv: list[str]) -> list[str]:
    unknown = [n for n in argv if n not in BENCHES]
    if unknown:
        raise ValueError(f"unknown benchmark {unknown[0]!r}: choose from {list(BENCHES)}")
    return argv or list(BENCHES)


def _run(names: list[str]) -> None:
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads")
    for name in names:
        print(name, BENCHES[name]())


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, _run, options=lambda: f"benchmarks: {', '.join(BENCHES)}")


if __name__ == "__main__":
    sys.exit(main())
