"""VMAS behind the domain protocol: one batch of ``vmas.make_env`` environments per evaluation.

- **Actions.** Discrete (``actions: discrete``, the default: VMAS's ``continuous_actions=False``),
  the same count for every agent; or continuous (``actions: continuous``): each agent's d-D force
  in [-u, u] (VMAS's ``u_range``; 2-D on navigation and balance), the agents' values side by side,
  clamped by VMAS (``clamp_actions``, as BenchMARL makes its VMAS envs). A scenario whose agents'
  actions differ in size or range is refused by name.
- **Observations.** Each agent's own, side by side (``obs_size`` each): decentralized heads read
  their own agent's, as MAPPO's and QMIX's actors do.
- **Rewards.** VMAS's per-agent rewards (``reward=env``) label the learner's transitions.
- **Episodes.** At most ``horizon`` steps (BenchMARL's 100); an episode ends early where the
  scenario says it is done (``navigation``: every agent on its goal). Past that, its rows are
  held out of the data and the scores.
- **Scores.** ``return``: each agent's episode return, averaged over the agents (BenchMARL's
  ``eval/reward/episode_reward_mean`` once averaged over episodes); and ``success``, the task's
  sparse team measure where :data:`SUCCESS` has one (else ``terminated``: whether the episode
  ended before the horizon). The EA selects on the scenario's ``fitness``: ``return`` (the
  default) or ``success``.
- **Same seed, same numbers.** VMAS keeps its own random state, apart from torch's global one,
  and :meth:`VMASDomain.start` seeds it with a number drawn from the run's generator; each
  evaluation then runs alone on its batch, so a run repeats, and resumes, exactly. The E episodes
  of one draw differ between policies (VMAS resets a batch's rows with independent draws).
- **States.** VMAS's environments are stateful: only the newest state of an evaluation may be
  stepped, so rollouts cannot go on from an earlier state (MOP-BS's ``merl.rl_restarts``).
"""

from __future__ import annotations

import importlib.util
import warnings
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import torch

from erl_sb3.domains.base import Domain, DomainError
from erl_sb3.utils.config_files import config_dir, load_mapping


def _vmas() -> Any:
    if importlib.util.find_spec("vmas") is None:
        raise DomainError("domain=vmas needs VMAS: pip install 'erl-sb3[vmas]'")
    import vmas

    return vmas


def scenario_names() -> list[str]:
    """The scenarios VMAS ships (its own, MPE's and the debug ones)."""
    vmas = _vmas()
    return [*vmas.scenarios, *vmas.mpe_scenarios, *vmas.debug_scenarios]


def scenario_config(name: str) -> dict[str, Any]:
    """``configs/vmas/<name>.yaml`` (BenchMARL 1.5.2's task config for the scenarios its paper
    benchmarks, and dispersion) where there is one, else VMAS's defaults for ``name``; with
    ``horizon``, BenchMARL's ``max_steps``, 100, ``fitness``, ``return``, and ``actions``,
    ``discrete``, unless the file says otherwise."""
    path = config_dir() / "vmas" / f"{name}.yaml"
    defaults = {"name": name, "horizon": 100, "fitness": "return", "actions": "discrete"}
    return {**defaults, **(load_mapping(path, "vmas") if path.exists() else {})}


#: The sparse team measure of a task, where its scenario has one: whether the team has succeeded
#: at a step (from the environments and the step's done flags). navigation: every agent on its
#: goal; dispersion: every food eaten (both are VMAS's done); balance: the package on its goal
#: (its done is that, or the package on the ground).
SUCCESS: dict[str, Callable[[Any, torch.Tensor], torch.Tensor]] = {
    "navigation": lambda env, dones: dones,
    "dispersion": lambda env, dones: dones,
    "balance": lambda env, dones: env.scenario.world.is_overlapping(
        env.scenario.package, env.scenario.package.goal
    ),
}
#: What ``fitness`` (a scenario key) may name: the score the EA selects on.
FITNESS = ("return", "success")
#: What ``actions`` (a scenario key) may name: VMAS's discrete actions or its continuous forces.
ACTIONS = ("discrete", "continuous")


class VMASDraw(NamedTuple):
    """E episodes to start: VMAS's seed for their batch."""

    episodes: int
    seed: int


class VMASState(NamedTuple):
    """B VMAS episodes after ``t`` steps (a view of the live environments: see the module)."""

    obs: torch.Tensor  # (B, N * obs_size) the agents' observations side by side
    pos: torch.Tensor  # (B, N, 2) the agents' positions (for the picture)
    landmarks: torch.Tensor  # (B, L, 2) the landmarks' positions (goals, packages, ...)
    rewards: torch.Tensor  # (B, N) each agent's reward for the step into this state
    returns: torch.Tensor  # (B, N) each agent's rewards summed over the episode's steps
    succeeded: torch.Tensor  # (B,) bool: the team succeeded at some step (SUCCESS; else: it ended early)
    alive: torch.Tensor  # (B, N) bool: the episode goes on (all of its agents, or none)
    t: int

    @property
    def batch_size(self) -> int:
        return self.obs.shape[0]


class VMASDomain(Domain):
    """A cooperative VMAS scenario with discrete or continuous actions (see the module's docstring).

    :param scenario: a VMAS scenario's name (``navigation``, ``balance``, ...), which starts from
        :func:`scenario_config`, or a mapping ``{"name": ..., "horizon": ..., **settings}`` as
        ``configs/vmas/*.yaml`` holds it (``horizon``: the most steps an episode takes,
        BenchMARL's ``max_steps``, 100 by default; ``actions``: ``discrete`` (default) or
        ``continuous``; the rest the scenario's own settings).
    :param device: where VMAS simulates.
    :param kwargs: settings over the scenario's.
    """

    name = "vmas"
    has_env_rewards = True

    def __init__(
        self, scenario: str | Mapping[str, Any] = "navigation", device: Any = "cpu", **kwargs: Any
    ) -> None:
        vmas = _vmas()
        if isinstance(scenario, str):
            scenario = scenario_config(scenario) if scenario in scenario_names() else {"name": scenario}
        settings = {"horizon": 100, "fitness": "return", "actions": "discrete", **scenario, **kwargs}
        name, horizon, fitness = settings.pop("name", None), settings.pop("horizon"), settings.pop("fitness")
        actions = settings.pop("actions")
        if not isinstance(name, str) or name not in scenario_names():
            raise DomainError(f"VMAS has no scenario {name!r}: choose one of {', '.join(scenario_names())}")
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise DomainError(f"scenario.horizon={horizon!r} is invalid: expected an integer >= 1")
        if fitness not in FITNESS or (fitness == "success" and name not in SUCCESS):
            raise DomainError(
                f"scenario.fitness={fitness!r} is invalid: choose return, or success on {', '.join(SUCCESS)} "
                "(the tasks with a sparse team measure)"
            )
        if actions not in ACTIONS:
            raise DomainError(f"scenario.actions={actions!r} is invalid: choose {' or '.join(ACTIONS)}")
        self.scenario, self.horizon, self.fitness, self.device = name, horizon, fitness, torch.device(device)
        self.continuous = actions == "continuous"
        other = "success" if name in SUCCESS else "terminated"
        #: The scores, the fitness first (instance attributes: they follow the scenario).
        self.score_names = ("return", other) if fitness == "return" else ("success", "return")
        self.champion_scores = self.score_names[1:]
        self.kwargs = settings
        self._make = vmas.make_env
        self._envs: dict[int, Any] = {}
        probe = self._env(1)
        actions, observations = probe.action_space.spaces, probe.observation_space.spaces
        # VMAS's spaces are gym's (not gymnasium's): read them by name
        if self.continuous:
            self._continuous_actions(actions, probe.action_space)
        elif not all(type(a).__name__ == "Discrete" for a in actions) or len({a.n for a in actions}) != 1:
            raise DomainError(
                f"VMAS {name!r} has actions {probe.action_space}: MERL's heads need discrete actions, the "
                "same count for every agent"
            )
        if len({o.shape for o in observations}) != 1 or len(observations[0].shape) != 1:
            raise DomainError(
                f"VMAS {name!r} gives observations of shapes {[o.shape for o in observations]}: the "
                "heads need one flat observation size for every agent"
            )
        self.n_agents = len(actions)
        self.n_actions = int(actions[0].shape[0]) if self.continuous else int(actions[0].n)
        self.obs_size = int(observations[0].shape[0])
        self.obs_dim = self.n_agents * self.obs_size

    def _continuous_actions(self, actions: Any, space: Any) -> None:
        """Set ``action_size`` and ``action_bound`` from VMAS's per-agent ``Box`` spaces, or refuse
        spaces that differ between agents or are not one symmetric box."""
        shapes = {a.shape for a in actions if type(a).__name__ == "Box"}
        lows, highs = ({float(x) for a in actions for x in getattr(a, k).ravel()} for k in ("low", "high"))
        if len(shapes) != 1 or len(next(iter(shapes))) != 1 or len(highs) != 1 or lows != {-h for h in highs}:
            raise DomainError(
                f"VMAS {self.scenario!r} has continuous actions {space}: MERL's heads need one box "
                "Box(-u, u, (d,)) of the same size and range for every agent"
            )
        self.action_size, self.action_bound = int(next(iter(shapes))[0]), highs.pop()

    @classmethod
    def scenario_option(cls, option: str) -> dict[str, Any]:
        return scenario_config(option)

    @classmethod
    def scenario_help(cls) -> str:
        tasks = sorted(p.stem for p in (config_dir() / "vmas").glob("*.yaml"))
        if importlib.util.find_spec("vmas") is None:
            return f"{', '.join(tasks)} (BenchMARL's task configs); pip install 'erl-sb3[vmas]' for VMAS"
        others = [n for n in scenario_names() if n not in tasks]
        return f"{', '.join(tasks)} (BenchMARL's task configs), or with VMAS's defaults {', '.join(others)}"

    def _env(self, batch: int) -> Any:
        """The environments of one batch size, made once (about 0.1 s each)."""
        if batch not in self._envs:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    env = self._make(
                        self.scenario,
                        num_envs=batch,
                        device=self.device,
                        continuous_actions=self.continuous,
                        **({"clamp_actions": True} if self.continuous else {}),
                        **self.kwargs,
                    )
                except TypeError as e:
                    raise DomainError(
                        f"VMAS {self.scenario!r} refused its settings {self.kwargs}: {e}"
                    ) from e
            for w in caught:  # VMAS only warns of a setting its scenario does not read: a typo
                if "not used by the scenario" in str(w.message):
                    raise DomainError(f"VMAS {self.scenario!r} refused its settings: {w.message}")
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            self._envs[batch] = env
        return self._envs[batch]

    def draw(self, episodes: int, generator: torch.Generator) -> VMASDraw:
        return VMASDraw(episodes, int(torch.randint(2**31 - 1, (), generator=generator)))

    def start(self, drawn: VMASDraw, copies: int) -> VMASState:
        if not isinstance(drawn, VMASDraw):
            raise self.unsupported("going on from a rollout's state", "its environments keep their own state")
        b = drawn.episodes * copies
        env = self._env(b)
        obs = env.reset(seed=drawn.seed)
        zeros = torch.zeros(b, self.n_agents, device=self.device)
        alive = torch.ones(b, self.n_agents, dtype=torch.bool, device=self.device)
        succeeded = torch.zeros(b, dtype=torch.bool, device=self.device)
        return VMASState(torch.cat(obs, -1), *_positions(env), zeros, zeros, succeeded, alive, 0)

    def observe(self, state: VMASState) -> torch.Tensor:
        return state.obs

    def step(self, state: VMASState, actions: torch.Tensor) -> VMASState:
        env = self._env(state.batch_size)
        per_agent = actions.view(len(actions), self.n_agents, -1) if self.continuous else actions
        obs, rewards, dones, _ = env.step(list(per_agent.to(self.device).unbind(1)))
        rewards = torch.stack(rewards, -1)
        ongoing = state.alive & ~dones.unsqueeze(-1)
        returns = state.returns + rewards * state.alive  # the step that ends an episode counts
        now = SUCCESS[self.scenario](env, dones) if self.scenario in SUCCESS else dones
        succeeded = state.succeeded | (now & state.alive[:, 0])
        return VMASState(
            torch.cat(obs, -1), *_positions(env), rewards, returns, succeeded, ongoing, state.t + 1
        )

    def alive(self, state: VMASState) -> torch.Tensor:
        return state.alive

    def env_rewards(self, state: VMASState) -> torch.Tensor:
        return state.rewards

    def scores(self, history: list[VMASState], alive_t: torch.Tensor) -> torch.Tensor:
        final = history[-1]
        returns, succeeded = final.returns.mean(-1), final.succeeded.float()  # success, or terminated
        return torch.stack([returns, succeeded] if self.fitness == "return" else [succeeded, returns], 1)

    def references(self, episodes: int = 200, seed: int = 0) -> dict[str, float]:
        """The random walk (uniform actions) and the hold-position control (action 0, VMAS's
        no-op, or a zero force) on ``episodes`` episodes: their mean fitness, for the report's
        reference lines."""
        generator = torch.Generator().manual_seed(seed)
        drawn = self.draw(episodes, generator)
        shape = lambda s: (len(s.alive), self.n_agents * self.action_width)  # noqa: E731
        policies = {
            "random": lambda s: self.random_actions(shape(s), generator),
            "hold": lambda s: torch.zeros(shape(s), dtype=torch.float32 if self.continuous else torch.long),
        }
        out = {}
        for name, act in policies.items():
            history = self.rollout(self.start(drawn, 1), lambda s, act=act: act(s).to(self.device))
            out[name] = float(self.scores(history, torch.stack([h.alive for h in history]))[:, 0].mean())
        return out

    def save_picture(self, path: Any, history: list[VMASState], row: int = 0) -> Any:
        from erl_sb3.domains.vmas.render import save_episode

        return save_episode(path, history, row, f"VMAS {self.scenario}")

    def make_env(self, reward: Any = None) -> gym.Env:
        from erl_sb3.domains.env import DomainEnv

        return DomainEnv(VMASDomain(self.spec()["scenario"], self.device), reward)  # its own environments

    def spec(self) -> dict[str, Any]:
        scenario = {"name": self.scenario, "horizon": self.horizon, "fitness": self.fitness, **self.kwargs}
        if self.continuous:  # a discrete scenario's spec stays as older files saved it
            scenario["actions"] = "continuous"
        return {"domain": self.name, "scenario": scenario}


def _positions(env: Any) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, N, 2) the agents' and (B, L, 2) the landmarks' positions now."""
    agents = torch.stack([a.state.pos for a in env.world.agents], 1)
    marks = [m.state.pos for m in env.world.landmarks]
    return agents, torch.stack(marks, 1) if marks else agents.new_zeros(agents.shape[0], 0, 2)
