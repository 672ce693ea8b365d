"""Gymnasium env over the batched simulator, with a batch of one."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from erl_sb3.domains.mopbs.core import MOPBSSimulator, MOPBSState
from erl_sb3.domains.mopbs.scenario import Scenario, make_scenario
from erl_sb3.rewards.registry import RewardSpec, make_reward


def observation_space(scenario: Scenario) -> spaces.Box:
    """Box of the joint observation: positions within the farthest any agent can get in ``horizon``
    steps (own moves plus the current), task positions within the farthest task; flags and the
    remaining time in [0, 1]."""
    reach, step = 0.0, scenario.speed
    growth = 0.0
    if scenario.current is not None:
        step += float(np.linalg.norm(scenario.current.velocity))
        growth = float(np.linalg.norm(scenario.current.gradient, 2)) / scenario.comm_range
    for _ in range(scenario.horizon):
        reach = reach * (1 + growth) + step
    bound = min(1.01 * reach / scenario.obs_scale, float(np.finfo(np.float32).max))
    low = np.full(scenario.obs_dim, -bound, dtype=np.float32)
    high = np.full(scenario.obs_dim, bound, dtype=np.float32)
    n, k = scenario.n_agents, scenario.n_tasks
    low[2 : 3 * n : 3], high[2 : 3 * n : 3] = 0.0, 1.0
    i = 3 * n
    if scenario.obs_task_flags:
        low[i : i + k], high[i : i + k] = 0.0, 1.0
        i += k
    rt = scenario.random_tasks
    far = (
        rt.radius[1]
        if rt is not None
        else max(np.hypot(*np.subtract(t, scenario.base)) for t in scenario.tasks)
    ) / scenario.obs_scale
    if scenario.obs_task_positions:
        low[i : i + 2 * k], high[i : i + 2 * k] = -far, far
        i += 2 * k
    if scenario.obs_nearest_task:  # a task, or the base once all are done
        low[i : i + 2 * n], high[i : i + 2 * n] = -far, far
        i += 2 * n
    if scenario.obs_time:
        low[i], high[i] = 0.0, 1.0
    return spaces.Box(low, high, dtype=np.float32)


#: The keys of :func:`step_info`: every step's info, in the single and the vector env.
INFO_KEYS = ("agent_rewards", "alive", "prev_alive", "global_reward", "tasks_completed", "agents_alive")


def g_parts(sim: MOPBSSimulator, state: MOPBSState) -> dict[str, np.ndarray]:
    """(B,) G and its two parts for each episode of ``state``."""
    return {
        "global_reward": sim.global_reward(state).to(torch.int64).cpu().numpy(),
        "tasks_completed": state.done_tasks.sum(-1).cpu().numpy(),
        "agents_alive": state.alive.sum(-1).cpu().numpy(),
    }


def step_info(
    sim: MOPBSSimulator, prev: MOPBSState, state: MOPBSState, agent_rewards: torch.Tensor
) -> dict[str, np.ndarray]:
    """A step's info for each of B episodes, as (B, ...) arrays: the per-agent rewards, the alive
    flags after and before the step, and the state's G with its two parts (the single and the
    vector env both report these)."""
    return {
        "agent_rewards": agent_rewards.to(torch.float32).cpu().numpy(),
        "alive": state.alive.cpu().numpy(),
        "prev_alive": prev.alive.cpu().numpy(),
        **g_parts(sim, state),
    }


def new_episode(sim: MOPBSSimulator, rng: np.random.Generator, generator: torch.Generator) -> MOPBSState:
    """One new episode as an env draws it: the task positions from ``generator``, reseeded from the
    env's own ``rng`` (the single env and each vector sub-env alike)."""
    generator.manual_seed(int(rng.integers(2**63 - 1)))
    return sim.reset(1, generator=generator)


class MOPBSEnv(gym.Env):
    """MOP-BS, underwater orienteering with base-station connectivity, as a Gymnasium env.

    **Description.** N robots start at a base station and should visit far-away tasks, while
    every robot keeps a single- or multi-hop acoustic link (each hop at most ``comm_range``) to the
    base. A robot that loses the link is lost for good. The team's score G is the tasks completed
    plus the robots still alive at the end: with 4 robots and 4 tasks (``paper``), at most 8.

    **Action Space.** ``MultiDiscrete([8] * N)``: one of 8 moves per robot (E, NE, N, ..., SE),
    each ``speed`` long, taken by every robot at once. With the scenario's ``actions: heading``,
    ``Box(-pi, pi, (N,))``: each robot's heading angle in radians (0 east, pi/2 north), along
    which it moves ``speed``; any finite angle is taken, by its direction.

    **Observation Space.** A ``Box`` of ``float32``: for each robot its (x, y) relative to the base
    divided by ``obs_scale``, and its alive flag; then, as the scenario switches them on, the tasks'
    done flags, the task positions, each robot's nearest incomplete task (the base once all are
    done) and the remaining time. The bounds are how far any robot can get within the horizon.

    **Rewards.** The scalar reward is the reward plugin's team reward
    (:meth:`~erl_sb3.rewards.RewardFunction.team_reward`). With the default sparse ``global``
    reward it is G once, on the last step, so an episode's return is exactly G; for the other
    built-ins it is the sum of the per-robot rewards. ``info["agent_rewards"]`` holds the per-robot
    vector, ``info["alive"]`` and ``info["prev_alive"]`` the alive flags after and before the step,
    and every step's info has the state's ``global_reward`` (G), ``tasks_completed`` and
    ``agents_alive``, so a step cut short by a ``TimeLimit`` carries them too.

    **Starting State.** Every robot at the base, alive, every task not done. Fixed scenarios place
    the tasks where the scenario says; random ones draw them from the env's seeded generator
    (``reset(seed=...)``).

    **Episode End.** Terminated when every robot is lost; truncated at the scenario's ``horizon``
    (100 steps in ``paper``) otherwise.

    **Arguments.** ``scenario``: a name (``paper``, ``scale``, ``random``, ...), a YAML path, a
    mapping or a :class:`~erl_sb3.domains.mopbs.Scenario`. ``reward``: a reward plugin's name, a mapping
    ``{name: ..., <param>: ...}``, a class, an instance or a callable (default ``global``).
    ``device``: where the simulator's tensors live. ``render_mode``: ``rgb_array`` or ``human``
    (the trajectory so far).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | Path | dict[str, Any] | Scenario = "paper",
        reward: RewardSpec = None,
        device: str | torch.device = "cpu",
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is not supported: use one of {self.metadata['render_modes']}"
            )
        self.scenario = make_scenario(scenario)
        self.sim = MOPBSSimulator(self.scenario, device=device)
        self.reward_fn = make_reward(reward)
        self.render_mode = render_mode
        self.observation_space = observation_space(self.scenario)
        self.action_space = self.sim.action_space(self.scenario.n_agents)
        self.state: MOPBSState | None = None
        self._history: list[MOPBSState] = []
        self._task_seed: torch.Generator = torch.Generator()
        self._window: Any = None  # the pyplot figure of render_mode="human"

    @property
    def domain(self) -> MOPBSSimulator:
        """The simulator, as the domain protocol (:mod:`erl_sb3.domains`) sees it."""
        return self.sim

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.state = new_episode(self.sim, self.np_random, self._task_seed)
        self._history = [self.state]
        if self.render_mode == "human":
            self.render()
        return self._obs(), {}

    def step(self, action):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        a = self.sim.as_actions(action, (self.scenario.n_agents,)).unsqueeze(0)
        prev = self.state
        self.state = self.sim.step(prev, a)
        self._history.append(self.state)
        agent_rewards = self.reward_fn(self.sim, prev, a, self.state)
        reward = float(self.reward_fn.team_reward(self.sim, prev, self.state, agent_rewards)[0])
        terminated = bool(self.sim.terminated(self.state)[0])
        truncated = self.sim.truncated(self.state) and not terminated
        info: dict[str, Any] = {
            k: int(v[0]) if v.ndim == 1 else v[0]
            for k, v in step_info(self.sim, prev, self.state, agent_rewards).items()
        }
        if self.render_mode == "human":
            self.render()
        return self._obs(), reward, terminated, truncated, info

    def episode_summary(self) -> dict[str, int]:
        """G and its two parts for the current state (in every step's info)."""
        return {k: int(v[0]) for k, v in g_parts(self.sim, self.state).items()}

    def trajectory(self) -> dict[str, np.ndarray]:
        """The episode so far, as arrays for :func:`erl_sb3.domains.mopbs.render.draw_trajectory`."""
        from erl_sb3.domains.mopbs.render import trajectory_arrays

        return trajectory_arrays(self._history)

    def render(self):
        """``rgb_array``: the trajectory so far as an (H, W, 3) image. ``human``: the same picture in
        a matplotlib window (pyplot's backend; redrawn after every step), returning None."""
        if self.render_mode is None or self.state is None:
            return None
        from erl_sb3.domains.mopbs.render import draw_trajectory, figure_to_rgb

        if self.render_mode == "rgb_array":
            return figure_to_rgb(draw_trajectory(self.scenario, **self.trajectory()))
        import matplotlib.pyplot as plt

        if self._window is None or not plt.fignum_exists(self._window.number):
            self._window = plt.figure(figsize=(6.4, 6.4), dpi=100)
        draw_trajectory(self.scenario, **self.trajectory(), figure=self._window)
        plt.pause(1 / self.metadata["render_fps"])
        return None

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window)
            self._window = None

    def _obs(self) -> np.ndarray:
        return self.sim.observe(self.state)[0].cpu().numpy()
