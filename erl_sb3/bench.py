"""Benchmarks: ``python -m erl_sb3.bench [buffer] [checkpoint] [learner] [eval] [naive] [generation] [scaling]
[profile] [vector] [threads] [compile] [operators] [ray] [vmas] [device=cpu|cuda|auto] [threads=auto|N]
[agents=N,...] [population=K,...]`` (every speed benchmark by default, with the train config's
``threads=auto``).

* buffer: memory of 1e6 paper-scenario transitions in the MultiAgentReplayBuffer (array bytes and
  the process's resident-memory growth while filling it).
* checkpoint: seconds to save the default config's checkpoint after 3 generations (its replay
  buffer included) and to load it with MERL.load.
* learner: one TD step of learner=critic (ms), one of MultiHeadTD3 on headings (ms, and its ratio
  to the DQN's) and, with VMAS, on VMAS's continuous navigation, one of the portfolio's four stacked critics (merl.rl_learner=portfolio, ms), the
  Q-filtered crossover on 95 children (s), and a critic generation against an EA-only one, each arm as its experiment runs it, at the default
  population and on scale at population 100 (the full critic and the one cut to the EA's speed),
  as ratios measured in one run.
* eval: env-steps per second of the batched population evaluation (population 50 x 10 episodes x
  100 steps, N = 4 agents by default; ``population=`` and ``agents=`` take lists), with and without
  collecting transitions, for the default network (linear heads) and the paper's [64, 64] trunk.
* naive: the same policies run one by one through the Gymnasium env with ``model.predict``; checks
  that every G is identical and reports the speed-up.
* generation: seconds per MERL generation of the default train config.
* scaling: evaluation seconds as population, episodes and agents grow (``population=`` and
  ``agents=`` replace those curves' points), each part's seconds, and the growth order of the whole
  and of each part; peak memory.
* profile: milliseconds per step of each part of a collecting evaluation (policy forward, move,
  tasks and links, observation, reward labels, transitions, bookkeeping) at N = 8 and N = 64 (or
  ``agents=``), with the simulator's numba kernels and with its torch rules.
* compile: the eval benchmark plain and through torch.compile: seconds, compile time, when it pays
  off, and both against the naive loop.
* threads: the default configuration's evaluation and generation seconds, idle and with one core
  kept busy by another process, for threads=auto and 2 threads.
* vector: env-steps per second through the native Gymnasium VectorEnv and SB3 VecEnv at B = 1024
  (random actions), against SB3's DummyVecEnv of 8 single envs.
* operators (only when named; a learning diagnostic, not a speed benchmark): offspring-improvement
  rates of the critic-guided variation operators against mutation and SSNE on the same parents.
* ray (only when named: it needs Ray, and starts a local instance unless ``RAY_ADDRESS`` names a
  cluster): seconds of one greedy evaluation of populations of 10^4 and 10^5 sharded over 1 and
  2 Ray actors, against the local evaluator, with identical G.
* vmas (only when named: it needs VMAS): MERL's evaluation on VMAS navigation, population 100
  (``population=``) x 1 episode, greedy and collecting, against VMAS's own stepping of the batch.
"""

from __future__ import annotations

import contextlib
import functools
import math
import resource
import sys
import time
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import torch

from erl_sb3.domains.mopbs import MOPBSSimulator, kernels, make_scenario
from erl_sb3.domains.mopbs.envs import MOPBSEnv
from erl_sb3.domains.mopbs.homing import homing_vector
from erl_sb3.dqn import MultiAgentReplayBuffer, MultiHeadDQN
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.rewards import make_reward
from erl_sb3.utils.cli import run_cli


@contextlib.contextmanager
def _threads(threads: Any) -> Iterator[None]:
    """Run the block with torch's CPU threads set from a ``threads`` config value, then put the
    process's own count back (the benchmarks after this one use it)."""
    from erl_sb3.utils.threads import set_threads

    before = torch.get_num_threads()
    set_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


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
    population: Sequence[int] = (50,), agents: Sequence[int] = (4,), episodes: int = 10, repeats: int = 5,
    scenario: str = "paper", device: str = "cpu",
) -> dict[str, dict[str, float]]:  # fmt: skip
    """Seconds and env-steps per second of one batched evaluation, with and without collecting
    transitions, for the default network and for the paper's [64, 64] trunk, at each population
    (``population=``, policies of ``episodes`` episodes each) and team size (``agents=``)."""
    out = {}
    for n in agents:
        sim = MOPBSSimulator(make_scenario(scenario, horizon=100, n_agents=n), device=device)
        for k in population:
            for arch in (default_net_arch(), PAPER_TRUNK):
                model, pop = _population(k, sim.scenario, arch)
                evaluator = PopulationEvaluator(sim, model.q_net, make_reward("l1"))
                for collect in (False, True):
                    seconds, batch_steps = _timed(evaluator, pop.to(device), episodes, repeats, collect)
                    # Every batch step simulates all k x E episodes (the batch runs in lock-step).
                    size = f"N={n} k={k} " if (len(agents), len(population)) != (1, 1) else ""
                    out[f"{size}net_arch={arch} {'collect' if collect else 'no_collect'}"] = {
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
    """The batched evaluation against the naive loop, with identical G (run once per size: the
    compile benchmark reuses it)."""
    return dict(_naive(k, episodes, scenario))


@functools.cache
def _naive(k: int, episodes: int, scenario: str) -> dict[str, float]:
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


class _Stopwatch:
    """Seconds spent in wrapped callables, by part (wrapping leaves their behaviour alone)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def wrap(self, part: str, fn: Any) -> Any:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[part] = self.seconds.get(part, 0.0) + time.perf_counter() - t

        return timed


def bench_generation(
    generations: int = 5, overrides: Sequence[str] = (), device: str = "cpu", threads: Any = None
) -> dict[str, Any]:
    """Seconds per MERL generation of the default train config (with ``threads``, by default the
    config's ``auto``; the process's own count is put back afterwards), after one warm-up
    generation, and where they go: the population's evaluation, replay-buffer writes, DQN updates,
    the migrant's evaluation, selection and variation, and a checkpoint amortized over
    ``checkpoint_every`` generations. Steady generations, as :func:`bench_learner` times them:
    the buffer's unfilled pages are touched first, their once-per-run cost reported apart."""
    from erl_sb3.config import compose
    from erl_sb3.train import build

    cfg = compose([f"device={device}", *overrides])
    cfg["threads"] = cfg["threads"] if threads is None else threads  # what build() gives MERL
    with _threads(cfg["threads"]):
        return _generation_parts(build(cfg), cfg, generations)


def _generation_parts(merl: Any, cfg: dict[str, Any], generations: int) -> dict[str, Any]:
    """The timing of :func:`bench_generation`: each part's methods wrapped by a stopwatch."""
    import tempfile

    import erl_sb3.merl.merl as merl_module

    merl.generation()  # warm-up
    first_touch = _touch_buffer(merl.model.replay_buffer) if merl.reward.dense else 0.0
    watch = _Stopwatch()
    buffer, model = merl.model.replay_buffer, merl.model
    buffer.extend_batch = watch.wrap("buffer writes", buffer.extend_batch)
    model.train = watch.wrap("DQN updates", model.train)
    merl.evaluate_population = watch.wrap("population evaluation", merl.evaluate_population)
    merl.learner_step = watch.wrap("learner step", merl.learner_step)
    original = merl_module.next_generation
    merl_module.next_generation = watch.wrap("selection and variation", original)
    try:
        t = time.perf_counter()
        for _ in range(generations):
            merl.generation()
        per_generation = (time.perf_counter() - t) / generations
    finally:  # the instance attributes shadowed the methods: removing them restores the originals
        merl_module.next_generation = original
        del buffer.extend_batch, model.train, merl.evaluate_population, merl.learner_step
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        merl.save(tmp)
        checkpoint = (time.perf_counter() - t) / cfg["checkpoint_every"]
    w = {k: v / generations for k, v in watch.seconds.items()}
    parts = {
        "population evaluation (without buffer writes)": w["population evaluation"],
        "buffer writes": w.get("buffer writes", 0.0),
        "DQN updates": w.get("DQN updates", 0.0),
        "migrant evaluation": w["learner step"] - w.get("DQN updates", 0.0),
        "selection and variation": w["selection and variation"],
        f"checkpoint (1 in {cfg['checkpoint_every']})": checkpoint,
    }
    # The buffer writes happen inside the two evaluations; count them once.
    parts["population evaluation (without buffer writes)"] -= parts["buffer writes"]
    parts["migrant evaluation"] = max(parts["migrant evaluation"], 0.0)
    total = per_generation + checkpoint
    return {
        "seconds_per_generation": round(total, 4),
        "threads": torch.get_num_threads(),
        "parts_seconds": {k: round(v, 4) for k, v in parts.items()},
        "parts_share": {k: f"{100 * v / total:.1f}%" for k, v in parts.items()},
        "buffer_first_touch_s": round(first_touch, 3),
    }


def bench_compile(k: int = 50, episodes: int = 10, repeats: int = 5, device: str = "cpu") -> dict[str, Any]:
    """The eval benchmark's evaluation plain and through ``torch.compile`` (blocks of 10 steps):
    seconds, the compile time (the first call), the number of evaluations after which compiling
    pays off, and the speed-up over the naive loop (``bench_naive``); G must be identical."""
    model, pop = _population(k, "paper")
    pop = pop.to(device)
    sim = MOPBSSimulator(make_scenario("paper", horizon=100), device=device)
    plain = PopulationEvaluator(sim, model.q_net, make_reward("l1"))
    compiled = PopulationEvaluator(sim, model.q_net, make_reward("l1"), compile=True)
    t = time.perf_counter()
    first = compiled.evaluate(pop, episodes, torch.Generator().manual_seed(0))
    compile_seconds = time.perf_counter() - t
    reference = plain.evaluate(pop, episodes, torch.Generator().manual_seed(0))
    if not torch.equal(first.episode_fitness, reference.episode_fitness):
        raise AssertionError("compiled and plain evaluations gave different G")
    t_plain, _ = _timed(plain, pop, episodes, repeats, collect=False)
    t_compiled, _ = _timed(compiled, pop, episodes, repeats, collect=False)
    naive = bench_naive(k, episodes)
    out = {
        "plain_seconds": round(t_plain, 4), "compiled_seconds": round(t_compiled, 4),
        "speedup": round(t_plain / t_compiled, 2), "compile_seconds": round(compile_seconds, 1),
        "naive_seconds": round(naive["naive_seconds"], 2),
        "plain_vs_naive": round(naive["naive_seconds"] / t_plain), "compiled_vs_naive": round(naive["naive_seconds"] / t_compiled),
        "env_steps_per_s_compiled": round(k * episodes * first.batch_steps / t_compiled),
    }  # fmt: skip
    saved = t_plain - t_compiled
    out["pays_off_after_evaluations"] = math.ceil(compile_seconds / saved) if saved > 0 else None
    return out


def bench_threads(repeats: int = 3) -> dict[str, Any]:
    """The default configuration's evaluation (population 2000 x 1 episode) and MERL generation,
    idle and while another process (started here) keeps one core busy, with ``threads=auto`` and with
    2 threads; the loaded / idle ratio of each."""
    import subprocess

    from erl_sb3.config import compose
    from erl_sb3.utils.threads import resolve_threads

    cfg = compose([])
    model, pop = _population(cfg["ea"]["population_size"], cfg["scenario"])
    evaluator = PopulationEvaluator(
        MOPBSSimulator(make_scenario(cfg["scenario"])), model.q_net, make_reward("l1")
    )
    out: dict[str, Any] = {}
    for threads in (resolve_threads("auto"), 2):
        times = {}
        for load in ("idle", "loaded"):
            busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if load == "loaded" else None
            try:
                time.sleep(0.5 if busy else 0.0)
                with _threads(threads):
                    times[f"eval {load}"] = _timed(
                        evaluator, pop, cfg["ea"]["episodes"], repeats, collect=True
                    )[0]
                times[f"generation {load}"] = bench_generation(3, threads=threads)["seconds_per_generation"]
            finally:
                if busy is not None:
                    busy.kill()
                    busy.wait()
        name = f"threads={threads}" + (" (auto)" if threads == resolve_threads("auto") else "")
        out[name] = {k: round(v, 4) for k, v in times.items()}
        for part in ("eval", "generation"):
            out[name][f"{part} loaded/idle"] = round(times[f"{part} loaded"] / times[f"{part} idle"], 2)
    return out


#: The scaling curves: (what grows, its values); the others stay at k=50, E=10, N=4, T=100 (the
#: population curve runs one episode per policy).
SCALING = {
    "population": [10, 100, 1000, 10_000, 100_000],
    "agents": [4, 8, 16, 32, 64],
    "episodes": [1, 10, 100],
    "horizon": [50, 100, 200, 400],
}


def scaling_point(population: int = 50, episodes: int = 10, agents: int = 4, horizon: int = 100,
                  repeats: int = 2, device: str = "cpu") -> dict[str, Any]:  # fmt: skip
    """Seconds and env steps a second of one batched evaluation (collecting transitions, as MERL
    does), its parts' seconds (:func:`evaluation_parts`) and this process's peak resident memory,
    for one size."""
    scenario = make_scenario("paper", n_agents=agents, horizon=horizon)
    model, pop = _population(population, scenario)
    evaluator = PopulationEvaluator(MOPBSSimulator(scenario, device=device), model.q_net, make_reward("l1"))
    seconds, batch_steps = _timed(evaluator, pop.to(device), episodes, repeats, collect=True)
    parts = evaluation_parts(
        evaluator, pop.to(device), episodes, collect=True, warm_up=False
    )  # _timed warmed up
    rate = population * episodes * batch_steps / seconds  # every agent lives: every step counts
    return {
        "seconds": seconds,
        "env_steps_per_s": rate,
        "parts_seconds": parts,
        "peak_rss_MiB": _peak_rss_mib(),
    }


#: The parts of a population's evaluation that :func:`evaluation_parts` times, each without the
#: parts it calls: (part, what it is).
EVALUATION_PARTS = {
    "policy forward": "the population's Q-values and greedy actions (StackedQ)",
    "move": "step 1, the moves (the simulator's step less its settle)",
    "tasks and links": "steps 2-3, tasks completed and the link rule (MOPBSSimulator.settle)",
    "observation": "MOPBSSimulator.observe",
    "reward labels": "the reward plugin's compute, once per step after the rollout",
    "transitions": "assembling the collected transitions, less the reward's compute",
    "bookkeeping": "the rest: the loop, the kept states, the reach metric, the scores",
}


def evaluation_parts(
    evaluator: PopulationEvaluator, pop: torch.Tensor, episodes: int, collect: bool, warm_up: bool = True
) -> dict[str, float]:
    """Seconds of each of :data:`EVALUATION_PARTS` in one evaluation (after a warm-up, unless the
    caller just ran one), timed by wrapping the evaluator's, simulator's and reward's methods for
    this call only."""
    spent = dict.fromkeys(EVALUATION_PARTS, 0.0)

    def timed(obj: Any, name: str, part: str, inner: str | None = None) -> None:
        method = getattr(obj, name)

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            before = spent[inner] if inner else 0.0
            t = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:  # a part's own time: less what its inner part spent meanwhile
                spent[part] += time.perf_counter() - t - ((spent[inner] - before) if inner else 0.0)

        setattr(obj, name, wrapper)

    sim, reward = evaluator.sim, evaluator.reward
    wrapped = [(evaluator, "_act", "policy forward", None), (sim, "step", "move", "tasks and links"),
               (sim, "settle", "tasks and links", None), (sim, "observe", "observation", None),
               (evaluator, "_transitions", "transitions", "reward labels")]  # fmt: skip
    if reward is not None:
        wrapped.append((reward, "compute", "reward labels", None))
    if warm_up:
        evaluator.evaluate(pop, episodes, torch.Generator().manual_seed(0), collect=collect)
    for obj, name, part, inner in wrapped:
        timed(obj, name, part, inner)
    try:
        t = time.perf_counter()
        evaluator.evaluate(pop, episodes, torch.Generator().manual_seed(0), collect=collect)
        total = time.perf_counter() - t
    finally:
        for obj, name, _, _ in wrapped:
            delattr(obj, name)  # the instance's wrapper: the class's method shows through again
    spent["bookkeeping"] = max(0.0, total - sum(spent.values()))
    return spent


def bench_profile(
    agents: Sequence[int] = (8, 64),
    population: Sequence[int] = (50,),
    episodes: int = 10,
    device: str = "cpu",
) -> dict[str, Any]:
    """Milliseconds per step of each part of a collecting evaluation (:data:`EVALUATION_PARTS`), with
    the simulator's numba kernels and with its torch rules (:func:`erl_sb3.domains.mopbs.kernels.use`), at each
    team size."""
    out: dict[str, Any] = {}
    for n in agents:
        scenario = make_scenario("paper", n_agents=n, horizon=100)
        for k in population:
            model, pop = _population(k, scenario)
            evaluator = PopulationEvaluator(
                MOPBSSimulator(scenario, device=device), model.q_net, make_reward("l1")
            )
            row = {}
            for kernel in ("numba", "torch") if device == "cpu" and kernels.AVAILABLE else ("torch",):
                with kernels.use(kernel == "numba"):
                    parts = evaluation_parts(evaluator, pop.to(device), episodes, collect=True)
                steps = scenario.horizon  # the bench's policies keep every agent alive to the horizon
                row[kernel] = {p: round(1e3 * s / steps, 3) for p, s in parts.items()}
                row[kernel]["total"] = round(sum(row[kernel].values()), 3)
            out[f"N={n} k={k} E={episodes}"] = row
    return out


def _peak_rss_mib() -> float:
    """This process's peak resident memory: Linux's VmHWM (``ru_maxrss`` of a child started by a
    big parent keeps the parent's peak), else ``ru_maxrss``."""
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:")) / 1024
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def bench_scaling(
    device: str = "cpu", agents: Sequence[int] | None = None, population: Sequence[int] | None = None
) -> dict[str, Any]:
    """Time, parts and peak memory of one evaluation as population (one episode each), agents,
    episodes and horizon grow (each point in a fresh process with 1 thread, so its peak memory is its
    own; ``agents=`` and ``population=`` replace those curves' points), and the growth order of the
    whole and of each part: the log-log slope between the last two points (1 = linear)."""
    import json
    import subprocess

    curves = {**SCALING, **{k: v for k, v in (("agents", agents), ("population", population)) if v}}
    out: dict[str, Any] = {}
    for kind, values in curves.items():
        curve = {}
        for value in values:
            args = {
                "population": 50,
                "episodes": 10,
                "agents": 4,
                "horizon": 100,
                kind: value,
                "device": device,
            }
            if kind == "population":
                args["episodes"] = 1  # up to 10^5 episodes in one batch
            code = (
                "import json, torch; torch.set_num_threads(1); "
                "from erl_sb3.utils.memory import retain_freed_memory; retain_freed_memory(); "
                f"from erl_sb3.bench import scaling_point; print(json.dumps(scaling_point(**{args!r})))"
            )
            result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
            curve[value] = json.loads(result.stdout.strip().splitlines()[-1])
        a, b = values[-2:]

        def order(ta: float, tb: float, a: float = a, b: float = b) -> float:
            return round(float(np.log(tb / ta) / np.log(b / a)), 2) if ta > 0 and tb > 0 else float("nan")

        out[kind] = {
            "seconds": {v: round(c["seconds"], 4) for v, c in curve.items()},
            "env_steps_per_s": {v: round(c["env_steps_per_s"]) for v, c in curve.items()},
            "peak_rss_MiB": {v: round(c["peak_rss_MiB"]) for v, c in curve.items()},
            "growth_order": order(curve[a]["seconds"], curve[b]["seconds"]),
            "last/previous": round(curve[b]["seconds"] / curve[a]["seconds"], 2),
            "parts_seconds": {
                v: {p: round(t, 4) for p, t in c["parts_seconds"].items()} for v, c in curve.items()
            },
            "parts_growth_order": {
                p: order(curve[a]["parts_seconds"][p], curve[b]["parts_seconds"][p]) for p in EVALUATION_PARTS
            },
        }
    return out


def bench_vector(
    num_envs: int = 1024, steps: int = 200, scenario: str = "paper", device: str = "cpu"
) -> dict[str, float]:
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
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", scenario=scenario, device=device
    )
    vector.reset(seed=0)
    sb3 = MOPBSVecEnv(num_envs, scenario=scenario, device=device)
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


#: The run the ``operators`` benchmark trains its critic in: the budget benchmark's MERL settings
#: with the persistent critic (every learner option), on a tuning seed.
OPERATOR_RUN = (
    "scenario=paper_flags", "reward=events", "ea.population_size=100", "ea.elites=5", "merl.rl_learner=persistent",
    "merl.rl_slot=worst", "dqn.double_q=true", "dqn.dueling=true", "dqn.tau=0.005", "dqn.target_update_interval=1",
    "seed=100", "progress=false",
)  # fmt: skip


def bench_operators(
    at: Sequence[int] = (10, 30, 60),
    pairs: int = 200,
    overrides: Sequence[str] = OPERATOR_RUN,
    threads: Any = None,
) -> dict[str, Any]:
    """Offspring-improvement rates of each variation operator against plain mutation and SSNE on
    the same parents (:func:`erl_sb3.merl.variation.offspring_improvement`), at each generation
    of ``at`` of one MERL run with a persistent critic. Not a speed benchmark: a learning
    diagnostic, which is why it lives with the others' command line."""
    from erl_sb3.config import compose
    from erl_sb3.merl.variation import offspring_improvement
    from erl_sb3.train import build

    cfg = compose(list(overrides))
    out = {}
    cfg["threads"] = cfg["threads"] if threads is None else threads  # what build() gives MERL
    with _threads(cfg["threads"]):
        merl = build(cfg)
        for g in at:
            merl.learn(g - merl.num_generations)
            merl.evaluate_population()  # the last generation's children
            out[f"generation {g}"] = offspring_improvement(merl, pairs, seed=g)
    return out


def bench_checkpoint(
    generations: int = 3, repeats: int = 3, overrides: Sequence[str] = (), threads: Any = None
) -> dict[str, Any]:
    """Seconds to write a checkpoint of the default train config after ``generations`` generations
    (its replay buffer full of their rollouts) and to load it again with ``MERL.load``, the whole
    object rebuilt; the fastest and slowest of ``repeats``."""
    import tempfile
    from pathlib import Path

    from erl_sb3.config import compose
    from erl_sb3.merl import MERL
    from erl_sb3.train import build

    cfg = compose(["reward=l1", *overrides])
    cfg["threads"] = cfg["threads"] if threads is None else threads  # what build() gives MERL
    with _threads(cfg["threads"]), tempfile.TemporaryDirectory() as d:
        merl = build(cfg).learn(generations)
        save, load = [], []
        for _ in range(repeats):
            t = time.perf_counter()
            path = merl.save(d)
            save.append(time.perf_counter() - t)
            t = time.perf_counter()
            MERL.load(d, device="cpu", threads=None)
            load.append(time.perf_counter() - t)
        size = Path(path).stat().st_size
    return {"transitions": merl.model.replay_buffer.n_transitions, "MiB": round(size / 2**20, 1),
            "save_s": [round(min(save), 3), round(max(save), 3)], "load_s": [round(min(load), 3), round(max(load), 3)]}  # fmt: skip


def experiment_arm(experiment: str, method: str) -> list[str]:
    """The train overrides of ``method``'s cells in ``experiment`` (seed 0), as
    :func:`erl_sb3.experiment.make_cells` makes them, so that a bench times an arm exactly as its
    experiment runs it."""
    from erl_sb3.experiment import load_experiment, make_cells

    cells = make_cells(load_experiment([f"experiment={experiment}", "seeds=[0]"]))
    return list(next(c for c in cells if c.method == method).overrides)


#: bench_learner's runs, (experiment, method) each: EA-only and the hybrids whose generations are
#: timed against it, at the default population and on scale at population 100 (at both also the
#: hybrid with its learner cut to the EA's speed).
LEARNER_RUNS = {
    "default": {
        "ea_only": ("default_critic", "ea_only"),
        "critic": ("default_critic", "merl_critic_qfilter"),  # learner=critic reward=events
        "fast": ("default_critic_wall", "merl_critic_fast"),
    },
    "scale": {
        "ea_only": ("scale_critic", "ea_only"),
        "critic": ("scale_critic", "merl_critic_qfilter"),
        "fast": ("scale_critic_wall", "merl_critic_fast"),
    },
}


#: bench_learner's MultiHeadTD3 run: the headings experiment's ``td3`` arm (the td3 defaults), at
#: the timed DQN step's batch.
TD3_RUN = (
    "scenario=headings",
    "learner=plan",
    "reward=l1",
    "merl.rl_learner=persistent",
    "td3.gradient_steps=20",
)

#: bench_learner's MultiHeadTD3 run on forces: the VMAS continuous experiment's ``best`` arm
#: (navigation; a decentralized actor with a trained trunk, tanh heads), at its own batch.
TD3_BOX_RUN = ("vmas_navigation_continuous", "best")

#: The steady state that bench_learner times: the TD steps and the distillation compiled, as a
#: run's are (``auto``) once its critic has taken ``COMPILE_AFTER`` TD steps.
COMPILED = ("dqn.compile=true", "merl.distill_compile=true")


def bench_learner(
    generations: int = 3,
    td_steps: int = 300,
    children: int = 95,
    overrides: Sequence[str] = (),
    device: str = "cpu",
    threads: Any = None,
) -> dict[str, Any]:
    """What the RL half costs, measured in one run: one TD step of ``learner=critic`` at the
    default configuration (milliseconds, batch ``dqn.batch_size``, the mean of ``td_steps``) and one
    of the critic portfolio's stacked step (``merl.rl_learner=portfolio``'s four critics); the
    Q-filtered crossover on ``children`` children (seconds, ``merl.distill_steps`` steps each); and
    seconds per generation of the hybrid against EA-only, each arm as its experiment runs it
    (:data:`LEARNER_RUNS`): at the default population (``experiment=default_critic``) and on
    ``scale`` at population 100 (``experiment=scale_critic``), and beside each the hybrid with its
    learner cut to the EA's speed (``merl_critic_fast`` of ``default_critic_wall`` and
    ``scale_critic_wall``), as ratios. Each run first takes ``generations`` generations, so that the
    critic has trained and the buffer holds data, then writes the buffer's unfilled rows once
    (their first touch, reported apart as ``buffer_first_touch_s``), then times ``generations``
    more: the steady cost of a generation. The TD steps and the distillation are compiled
    (:data:`COMPILED`), as a run's are once it has taken ``COMPILE_AFTER`` TD steps; the eager
    step's time is reported beside (``td_step_eager_ms``). Last, one step of ``MultiHeadTD3``
    on ``scenario=headings`` (:data:`TD3_RUN`: the written-out step, ``td3_step_ms``, and the
    autograd step beside, ``td3_step_autograd_ms``) and its ratio to the compiled DQN step at the
    same batch (``td3_to_dqn_step``); where VMAS is installed, the same two for VMAS's forces
    (:data:`TD3_BOX_RUN`, ``td3_box_step_ms`` and ``td3_box_step_autograd_ms``)."""
    from erl_sb3.config import compose
    from erl_sb3.train import build

    out: dict[str, Any] = {}
    touch = {}
    for where, arms in LEARNER_RUNS.items():
        seconds = {}
        for arm, (experiment, method) in arms.items():
            cfg = compose([*experiment_arm(experiment, method), *COMPILED, f"device={device}", *overrides])
            cfg["threads"] = cfg["threads"] if threads is None else threads  # what build() gives MERL
            with _threads(cfg["threads"]):
                merl = build(cfg).learn(generations)
                if merl.reward.dense:  # a run that collects transitions
                    touch[f"{where}_{arm}"] = round(_touch_buffer(merl.model.replay_buffer), 3)
                t = time.perf_counter()
                merl.learn(generations)
                seconds[arm] = (time.perf_counter() - t) / generations
                if (where, arm) == ("default", "critic"):
                    out["td_step_ms"] = round(1e3 * _td_step_seconds(merl, td_steps), 3)
                    batch = merl.model.batch_size
                    setting, merl.model.compile = merl.model.compile, False
                    out["td_step_eager_ms"] = round(1e3 * _td_step_seconds(merl, td_steps), 3)
                    merl.model.compile = setting
                    out["portfolio_td_step_ms"] = round(1e3 * _portfolio_step_seconds(merl, td_steps), 3)
                    out["qfilter_s"] = round(_qfilter_seconds(merl, children), 3)
        out[f"{where}_generation_s"] = {arm: round(s, 3) for arm, s in seconds.items()}
        for arm, s in seconds.items():
            if arm != "ea_only":
                out[f"{where}_{arm}_ratio"] = round(s / seconds["ea_only"], 1)
    # MultiHeadTD3 at the DQN step's batch, and as VMAS's continuous experiments run it
    out.update(
        _td3_steps(
            "td3", [*TD3_RUN, f"td3.batch_size={batch}"], generations, td_steps, device, overrides, threads
        )
    )
    out["td3_to_dqn_step"] = round(out["td3_step_ms"] / out["td_step_ms"], 1)
    try:
        import vmas  # noqa: F401
    except ImportError:
        out["td3_box_step_ms"] = "VMAS is not installed (pip install 'erl-sb3[vmas]')"
    else:
        arm = experiment_arm(*TD3_BOX_RUN)
        out.update(_td3_steps("td3_box", arm, 1, td_steps, device, overrides, threads))
    out["buffer_first_touch_s"] = touch
    return out


def _td3_steps(
    name: str,
    run: Sequence[str],
    generations: int,
    steps: int,
    device: str,
    overrides: Sequence[str],
    threads: Any,
) -> dict[str, float]:
    """Milliseconds per ``MultiHeadTD3`` step of the train config ``run`` after ``generations``
    generations: the model's own step (``{name}_step_ms``: the written-out one where it applies)
    and the autograd step beside (``{name}_step_autograd_ms``)."""
    from erl_sb3.config import compose
    from erl_sb3.train import build

    cfg = compose([*run, f"device={device}", *overrides])
    cfg["threads"] = cfg["threads"] if threads is None else threads
    with _threads(cfg["threads"]):
        merl = build(cfg).learn(generations)
        own = _td_step_seconds(merl, steps)
        autograd = _td_step_seconds(merl, steps, merl.model.autograd_steps)
    return {f"{name}_step_ms": round(1e3 * own, 3), f"{name}_step_autograd_ms": round(1e3 * autograd, 3)}


def _touch_buffer(buffer: Any) -> float:
    """Seconds to write zeros (what they hold) into the replay buffer's unfilled rows. The first
    write to a page of memory costs more than the copy (on some VMs many times more); a run pays
    it once per page, while its buffer first fills, so the benches take it out of the generations
    they time and report it apart (``buffer_first_touch_s``)."""
    t = time.perf_counter()
    if not buffer.full:
        for key in buffer._ROWS:
            getattr(buffer, key)[buffer.pos :] = 0
    return time.perf_counter() - t


def _td_step_seconds(merl: Any, steps: int, train: Any = None) -> float:
    """Seconds per step of ``train`` (the model's ``train``, or another step of the same
    signature) at the model's batch, after a warm-up."""
    model = merl.model
    train = train or model.train
    train(10, model.batch_size)  # warm-up
    t = time.perf_counter()
    train(steps, model.batch_size)
    return (time.perf_counter() - t) / steps


def _portfolio_step_seconds(merl: Any, steps: int) -> float:
    """One stacked TD step of ``rl_learner=portfolio``'s critics (the merl defaults: three
    discounts and the Monte-Carlo critic), started from the run's critic."""
    from erl_sb3.merl.learners import PortfolioLearner

    portfolio, start = PortfolioLearner(), merl.model.parameters_to_vector()
    portfolio.train(merl, start, 10)  # warm-up
    t = time.perf_counter()
    portfolio.train(merl, start, steps)
    return (time.perf_counter() - t) / steps


def _qfilter_seconds(merl: Any, n: int) -> float:
    """The run's variation (the Q-filtered crossover) on ``n`` children of random parents."""
    pop, fitness = merl.population, merl.scores[:, 0]
    g = torch.Generator().manual_seed(0)
    first, second = (torch.randint(len(pop), (n,), generator=g) for _ in range(2))
    args = (pop[first].clone(), pop[first], pop[second], fitness[first], fitness[second])
    t = time.perf_counter()
    merl.variation.vary(merl, *args)
    return time.perf_counter() - t


def bench_ray(sizes: Sequence[int] = (10_000, 100_000), actors: Sequence[int] = (1, 2)) -> dict[str, Any]:
    """Seconds of one evaluation (1 episode, 100 steps, every agent alive throughout) of each
    population size: local, and sharded over each number of Ray actors (one CPU each), as a
    speed-up over local; every G must equal the local evaluator's."""
    from erl_sb3.ea.sharded import RayEvaluator

    sim = MOPBSSimulator(make_scenario("paper", horizon=100))
    model, base = _population(1000, "paper")
    pops = {k: base.repeat(-(-k // len(base)), 1)[:k] for k in sizes}  # all run the whole horizon
    seconds: dict[int, dict[str, float]] = {k: {} for k in sizes}
    fitness: dict[int, dict[str, torch.Tensor]] = {k: {} for k in sizes}
    for n in (0, *actors):  # one evaluator at a time, so that its actors have the CPUs
        name = f"ray_{n}" if n else "local"
        evaluator = RayEvaluator(sim, model.q_net, actors=n) if n else PopulationEvaluator(sim, model.q_net)
        evaluator.evaluate(base[:100], 1, torch.Generator())  # warm-up (the actors start)
        for k, pop in pops.items():
            t = time.perf_counter()
            fitness[k][name] = evaluator.evaluate(pop, 1, torch.Generator()).fitness
            seconds[k][name] = time.perf_counter() - t
        if n:
            evaluator.close()
    out: dict[str, Any] = {}
    for k in sizes:
        if any(not torch.equal(f, fitness[k]["local"]) for f in fitness[k].values()):
            raise AssertionError("a sharded evaluation's G differs from the local evaluator's")
        local = seconds[k]["local"]
        out[f"population {k}"] = {
            **{f"{name}_s": round(s, 2) for name, s in seconds[k].items()},
            **{f"speedup_{name}": round(local / s, 2) for name, s in seconds[k].items() if name != "local"},
        }
    return out


def bench_vmas(population: Sequence[int] = (100,), repeats: int = 7, device: str = "cpu") -> dict[str, Any]:
    """MERL's evaluation on VMAS ``navigation`` (BenchMARL's task, 100 steps) against VMAS's own
    stepping of the same batch: ``population`` decentralized policies (the domain's defaults: a
    trunk of 64, linear heads) x 1 episode, greedy and collecting transitions (``reward=env``),
    against a reset and 100 ``env.step`` calls with actions drawn beforehand. Median seconds over
    ``repeats`` rounds of the three, after a warm-up; the ratios are the overhead of the policy
    forward and the bookkeeping."""
    return {f"population {k}": _vmas_point(k, repeats, device) for k in population}


def _vmas_point(k: int, repeats: int, device: str) -> dict[str, Any]:
    from erl_sb3.domains import make_domain
    from erl_sb3.domains.vmas import scenario_config
    from erl_sb3.merl.merl import initial_population

    domain = make_domain({"domain": "vmas", "scenario": scenario_config("navigation")}, device=device)
    model = MultiHeadDQN("MlpPolicy", domain.make_env("env"), policy_kwargs={"net_arch": [64], "decentralized": True},
                         buffer_size=1, device=device, seed=0)  # fmt: skip
    pop = initial_population(model, k).to(device)
    plain = PopulationEvaluator(domain, model.q_net)
    collecting = PopulationEvaluator(domain, model.q_net, make_reward("env"))
    vmas_env = domain._env(k)  # the very environments the evaluator steps
    shape = (domain.n_agents, k)
    actions = [
        list(torch.randint(domain.n_actions, shape).to(device).unbind(0)) for _ in range(domain.horizon)
    ]

    def own() -> None:
        vmas_env.reset(seed=0)
        for a in actions:
            vmas_env.step(a)

    runs = {
        "vmas_step": own,
        "greedy": lambda: plain.evaluate(pop, 1, torch.Generator().manual_seed(0)),
        "collecting": lambda: collecting.evaluate(pop, 1, torch.Generator().manual_seed(0), collect=True),
    }
    times: dict[str, list[float]] = {name: [] for name in runs}
    for fn in runs.values():
        fn()  # warm-up
    for _ in range(repeats):  # rounds of all three, so that a noisy moment falls on each alike
        for name, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    seconds = {name: sorted(t)[len(t) // 2] for name, t in times.items()}
    per_step = domain.horizon / plain.evaluate(pop, 1, torch.Generator().manual_seed(0)).batch_steps
    return {
        **{f"{name}_s": round(t, 3) for name, t in seconds.items()},
        "greedy_over_vmas": round(seconds["greedy"] / seconds["vmas_step"] * per_step, 2),
        "collecting_over_vmas": round(seconds["collecting"] / seconds["vmas_step"] * per_step, 2),
    }


BENCHES = {
    "buffer": bench_buffer,
    "checkpoint": bench_checkpoint,
    "eval": bench_eval,
    "naive": bench_naive,
    "generation": bench_generation,
    "scaling": bench_scaling,
    "profile": bench_profile,
    "vector": bench_vector,
    "threads": bench_threads,
    "compile": bench_compile,
    "operators": bench_operators,
    "learner": bench_learner,
    "ray": bench_ray,
    "vmas": bench_vmas,
}
#: Benchmarks run only when named: one measures learning, not speed; one needs Ray and starts it;
#: one needs VMAS (the extra ``vmas``).
NAMED_ONLY = {"operators", "ray", "vmas"}


def _parse(argv: list[str]) -> tuple[list[str], dict[str, Any]]:
    """(benchmarks, options): ``device=cpu|cuda|auto`` (for the benchmarks that take one),
    ``threads=auto|N`` (the train config's default, auto, unless given), and ``agents=`` and
    ``population=`` (comma-separated sizes, for eval, profile and scaling)."""
    from erl_sb3.runs import resolve_device
    from erl_sb3.utils.threads import resolve_threads

    options: dict[str, Any] = {"device": "cpu", "threads": "auto"}
    names = []
    for item in argv:
        key, sep, value = item.partition("=")
        if sep and key in SIZES:
            options[key] = _sizes(key, value)
        elif sep and key in ("device", "threads"):
            options[key] = int(value) if key == "threads" and value.isdigit() else value
        elif item in BENCHES:
            names.append(item)
        else:
            raise ValueError(
                f"unknown benchmark or option {item!r}: choose from {list(BENCHES)}, "
                "device=, threads=, agents=, population="
            )
    options["device"] = resolve_device(options["device"])
    resolve_threads(options["threads"])
    return names or [n for n in BENCHES if n not in NAMED_ONLY], options


#: The size options, each a comma-separated list of integers >= 1.
SIZES = ("agents", "population")


def _sizes(key: str, value: str) -> tuple[int, ...]:
    """``agents=8,64`` -> (8, 64); ``population=1e4,1e5`` -> (10000, 100000)."""
    try:
        numbers = [float(v) for v in value.split(",")]
    except ValueError:
        numbers = []
    if not numbers or any(not x.is_integer() or x < 1 for x in numbers):
        raise ValueError(f"{key}={value!r} is invalid: expected comma-separated integers >= 1")
    return tuple(int(x) for x in numbers)


def _run(parsed: tuple[list[str], dict[str, Any]]) -> None:
    import inspect

    from erl_sb3.utils.threads import set_threads

    names, options = parsed
    set_threads(options["threads"])
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, device {options['device']}")
    for name in names:
        bench = BENCHES[name]
        takes = inspect.signature(bench).parameters
        print(name, bench(**{k: v for k, v in options.items() if k in takes}))


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(
        __doc__,
        argv,
        _parse,
        _run,
        options=lambda: (
            f"benchmarks: {', '.join(BENCHES)}; options: device=cpu|cuda|auto, threads=auto|N, "
            "agents=N[,N...], population=K[,K...]"
        ),
    )


if __name__ == "__main__":
    sys.exit(main())
