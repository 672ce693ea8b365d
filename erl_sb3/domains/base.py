"""The domain protocol: what the EA, :class:`~erl_sb3.dqn.MultiHeadDQN`, the replay buffer, the
rewards and the commands need of a simulator, and nothing more.

A domain simulates B episodes of N agents in lock-step, as VMAS's ``Environment`` and Gymnasium's
``VectorEnv`` do, with a state that is a ``NamedTuple`` of tensors whose last field is the step
count ``t``. MOP-BS's states are values (old states stay valid, so a rollout can go on from any
of them); a stateful simulator such as VMAS returns a state that only the next ``step`` may take.

- :meth:`Domain.draw` picks E episodes from a generator (the same generator, the same episodes)
  and :meth:`Domain.start` starts them for each of k policies (rows are policy-major);
- :meth:`Domain.observe` gives the (B, obs_dim) observation that the heads read: MOP-BS's joint
  one, or, where each agent observes on its own (``obs_size``), the agents' observations side by
  side, agent after agent, which decentralized heads split (each head reads its own agent's);
- :meth:`Domain.step` takes (B, N) actions: integers below ``n_actions``, or, in a
  :attr:`~Domain.continuous` domain, one heading angle in radians per agent, or where
  :attr:`~Domain.action_size` is d, (B, N * d): each agent's d values in
  [-:attr:`~Domain.action_bound`, :attr:`~Domain.action_bound`], agent after agent (VMAS's forces);
- :meth:`Domain.alive` says which agents still act (B, N); an episode whose agents are all gone
  has ended, and :meth:`Domain.truncated` says when the horizon is reached;
- :meth:`Domain.scores` gives each episode's ``score_names`` columns at its end, the team fitness
  first: what the EA selects on and the report shows.

The options that belong to one domain (MOP-BS's ``ea.init=homing``, its archive's cells) are
methods here that the domain overrides; asked of another domain they raise
:class:`DomainError`, naming the domain and the option.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from erl_sb3.utils.errors import ReportedError


class DomainError(ReportedError, ValueError):
    """An option or input that this domain does not have."""


class Domain(ABC):
    """A batched multi-agent simulator behind one interface (see the module's docstring).

    Subclasses set the attributes below in ``__init__`` and implement the abstract methods.
    """

    #: The registry's name of the domain (``domain=`` on the command line).
    name: ClassVar[str] = ""
    #: The columns of :meth:`scores`, the team fitness first.
    score_names: ClassVar[tuple[str, ...]] = ("fitness",)
    #: The scores of each generation's champion that MERL's metrics carry (``champion_<name>``).
    champion_scores: ClassVar[tuple[str, ...]] = ()
    #: Whether :meth:`step`'s states are plain values that ``torch.compile`` can trace.
    compilable: ClassVar[bool] = False
    #: Whether the simulator gives per-agent rewards of its own (:meth:`env_rewards`, ``reward=env``).
    has_env_rewards: ClassVar[bool] = False

    #: Whether an agent's action is a heading angle in radians, a ``Box(-pi, pi)``, instead of an
    #: integer below ``n_actions`` (MOP-BS's ``actions: heading``), or a box of values.
    continuous: bool = False
    #: A continuous agent's action: None for one heading angle (periodic), or d for d values in
    #: [-action_bound, action_bound] (VMAS's 2-D forces with ``actions: continuous``).
    action_size: int | None = None
    #: The bound of a continuous action's values: pi for headings.
    action_bound: float = math.pi
    #: The scenario's ``actions`` value that gives discrete actions, for the errors that point there.
    discrete_actions: ClassVar[str] = "discrete"

    n_agents: int
    n_actions: int
    obs_dim: int  # the observation's width
    obs_size: int | None  # each agent's own observation (obs_dim = N * obs_size), None where none
    horizon: int
    device: torch.device

    # --- episodes --------------------------------------------------------------------------------
    @abstractmethod
    def draw(self, episodes: int, generator: torch.Generator) -> Any:
        """What ``episodes`` new episodes start from, drawn with ``generator`` (a CPU generator, so
        that every device draws the same): a state of E episodes, or the domain's own record."""

    @abstractmethod
    def start(self, drawn: Any, copies: int) -> Any:
        """The state of ``copies`` × E episodes, policy-major, that :meth:`draw`'s E episodes start
        (or a state of E episodes goes on from, where states are values)."""

    @abstractmethod
    def observe(self, state: Any) -> torch.Tensor:
        """(B, obs_dim) the observation (see the module's docstring)."""

    @abstractmethod
    def step(self, state: Any, actions: torch.Tensor) -> Any:
        """The next state after the (B, N) ``actions``: integers, or angles where :attr:`continuous`."""

    @property
    def action_width(self) -> int:
        """The values of one agent's action: 1, or a box's ``action_size``."""
        return self.action_size or 1

    def action_space(self, agents: int = 1) -> gym.Space:
        """The actions of ``agents`` agents side by side: ``MultiDiscrete([n_actions] * agents)``
        (``Discrete`` for one agent alone, as PettingZoo gives it with ``agents=0``), or where
        continuous ``Box(-action_bound, action_bound, (max(agents, 1) * action_width,))``."""
        if self.continuous:
            b = self.action_bound
            return spaces.Box(-b, b, (max(agents, 1) * self.action_width,), np.float32)
        return (
            spaces.Discrete(self.n_actions)
            if agents == 0
            else spaces.MultiDiscrete([self.n_actions] * agents)
        )

    def random_actions(
        self, shape: tuple[int, ...], generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """Uniformly random actions of ``shape`` (on the CPU): integers below ``n_actions``, or
        continuous values in [-action_bound, action_bound). The random walk and epsilon-random
        exploration draw them."""
        if self.continuous:
            return (torch.rand(shape, generator=generator) * 2.0 - 1.0) * self.action_bound
        return torch.randint(self.n_actions, shape, generator=generator)

    def as_actions(self, action: Any, shape: tuple[int, ...]) -> torch.Tensor:
        """``action`` (of ``shape``) as the tensor that :meth:`step` takes (int64 moves, or float32
        continuous values), or a ValueError naming its shape and what is valid. A heading may be
        any finite angle: only its direction counts; a box's values must lie within its bound."""
        a = torch.as_tensor(np.asarray(action), device=self.device)
        if self.continuous:
            ok = a.dtype != torch.bool and bool(a.double().isfinite().all())
            if self.action_size is None:
                valid = "finite heading angles in radians"
            else:
                valid = f"numbers in [-{self.action_bound:g}, {self.action_bound:g}]"
                ok = ok and bool((a.double().abs() <= self.action_bound).all())
        else:
            valid = f"ints in [0, {self.n_actions})"
            whole = a == a.round() if a.is_floating_point() else True
            ok = bool(((a >= 0) & (a < self.n_actions) & whole).all())
        if tuple(a.shape) != shape or not ok:
            raise ValueError(
                f"actions of shape {tuple(a.shape)} are invalid: expected {shape}, {valid}; got {action!r}"
            )
        return a.to(torch.float32 if self.continuous else torch.int64)

    @abstractmethod
    def alive(self, state: Any) -> torch.Tensor:
        """(B, N) bool: the agents that still act; an episode with none has ended."""

    def truncated(self, state: Any) -> bool | torch.Tensor:
        """The horizon is reached: one bool for a batch in lock-step, (B,) for per-episode times."""
        return state.t >= self.horizon

    def all_truncated(self, state: Any) -> bool:
        """Whether every episode has reached the horizon (a batch in lock-step has one flag)."""
        flags = self.truncated(state)
        return flags if isinstance(flags, bool) else bool(flags.all())

    def rollout(self, state: Any, policy: Any) -> list[Any]:
        """The states from ``state`` on, each step's actions ``policy(state)`` (B, N), until every
        episode has ended or the horizon: what the scripted references play."""
        history = [state]
        while not self.all_truncated(state) and bool(self.alive(state).any()):
            state = self.step(state, policy(state))
            history.append(state)
        return history

    @abstractmethod
    def scores(self, history: list[Any], alive_t: torch.Tensor) -> torch.Tensor:
        """(B, len(score_names)) each episode's scores from its rollout's states ``history`` and
        their alive flags ``alive_t`` (T + 1, B, N), the team fitness first."""

    def hold(self, new: Any, old: Any, active: torch.Tensor) -> Any:
        """``new`` for the (B,) ``active`` episodes and ``old`` for the others: episodes at their own
        times, those past their horizon held. Only a domain whose states are values has it."""
        raise self.unsupported("episodes at their own times", "its states are not values")

    # --- what a learner and the commands build from it -------------------------------------------
    def make_env(self, reward: Any = None) -> gym.Env:
        """A Gymnasium env of one episode: observation Box (obs_dim,), :meth:`action_space`
        actions; the spaces a :class:`~erl_sb3.dqn.MultiHeadDQN` is built on.
        :class:`erl_sb3.domains.env.DomainEnv` is one for any domain (a stateful simulator gives
        it its own copy, so that its episodes do not run on the evaluator's)."""
        raise self.unsupported("a Gymnasium env", "its make_env() is not written")

    @abstractmethod
    def spec(self) -> dict[str, Any]:
        """Plain data, ``{"domain": name, **settings}``, that :func:`erl_sb3.domains.make_domain`
        rebuilds this domain from (saved in checkpoints and policy zips)."""

    @classmethod
    def scenario_option(cls, option: str) -> dict[str, Any]:
        """The scenario config that ``scenario=<option>`` selects on the command line."""
        return {"name": option}

    @classmethod
    def scenario_help(cls) -> str:
        """What ``--help`` says ``scenario=`` takes on this domain."""
        return "a mapping of its settings"

    @classmethod
    def from_spec(cls, settings: dict[str, Any], device: Any = "cpu") -> Domain:
        """The domain that :meth:`spec`'s ``settings`` (its name left out) describe."""
        return cls(**settings, device=device)

    def save_picture(self, path: Any, history: list[Any], row: int = 0) -> Any:
        """Write a PNG of episode ``row`` of a rollout's states ``history``: the agents' paths."""
        raise self.unsupported("a trajectory picture")

    def references(self) -> dict[str, float]:
        """The hand-written references' mean fitness that the report draws beside the methods
        (MOP-BS: random walk, nearest-task and relay chains, hold position); none by default."""
        return {}

    def env_rewards(self, state: Any) -> torch.Tensor:
        """(B, N) the per-agent rewards the simulator itself gave for the step into ``state``
        (``reward=env``)."""
        raise self.unsupported("reward=env", "it gives no rewards of its own: choose a reward plugin")

    # --- options that belong to one domain -------------------------------------------------------
    def unsupported(self, option: str, why: str = "") -> DomainError:
        """The error for an option that is another domain's own."""
        return DomainError(f"{option} is not available on the {self.name} domain{': ' + why if why else ''}")

    def initial_population(self, model: Any, k: int, init: str, generator: torch.Generator) -> torch.Tensor:
        """(k, D) a first population of ``init`` other than ``default`` (MOP-BS: ``homing``)."""
        raise self.unsupported(f"ea.init={init}", "use ea.init=default")

    def hold_position(self, model: Any) -> torch.Tensor:
        """(D,) the control that holds every agent where it starts (``ea.hold_position``)."""
        raise self.unsupported("ea.hold_position")

    def archive_cells(self, final: Any, k: int, episodes: int) -> Any:
        """(k, len(archive_dims())) each policy's cell of the MAP-Elites archive, at bin centres,
        from the final ``state`` of its first episode (``ea.archive_share``)."""
        raise self.unsupported("ea.archive_share")

    def state_archive(self) -> Any:
        """Go-Explore's archive of states (``merl.rl_restart_from=states``)."""
        raise self.unsupported("merl.rl_restart_from=states")

    def archive_dims(self) -> tuple[int, ...]:
        """The MAP-Elites archive's grid: the cells along each measure (``ea.archive_share``)."""
        raise self.unsupported("ea.archive_share")
