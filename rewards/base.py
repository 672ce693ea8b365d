"""The reward plugin interface: declared, typed, tunable parameters and checked per-agent output."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import TYPE_CHECKING, Any, ClassVar

import torch

from erl_sb3.utils.config_files import check_keys
from erl_sb3.utils.errors import ReportedError

if TYPE_CHECKING:
    from erl_sb3.domains.base import Domain


class RewardError(ReportedError, RuntimeError):
    """A reward plugin returned something that cannot go into a replay buffer."""


@dataclasses.dataclass(frozen=True)
class Param:
    """One declared parameter: default, valid bounds (inclusive) and the range Optuna searches."""

    default: float | int
    low: float | None = None
    high: float | None = None
    tune: tuple[float, float] | None = None
    log: bool = False
    type: type = float
    doc: str = ""

    def validate(self, name: str, owner: str, value: Any) -> float | int:
        """Return ``value`` cast to the declared type, or raise naming the parameter and its range."""
        valid = f"a {self.type.__name__} in [{self.low}, {self.high}]"
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TypeError(
                f"reward {owner!r} parameter {name}={value!r} has the wrong type: expected {valid}"
            )
        if self.type is int and not float(value).is_integer():
            raise TypeError(f"reward {owner!r} parameter {name}={value!r} must be {valid}")
        value = self.type(value)
        if (
            not math.isfinite(value)
            or (self.low is not None and value < self.low)
            or (self.high is not None and value > self.high)
        ):
            raise ValueError(
                f"reward {owner!r} parameter {name}={value!r} is out of bounds: expected {valid}"
            )
        return value


class RewardFunction:
    """Base class of every reward plugin.

    Subclasses set ``name``, declare ``params`` and implement :meth:`compute`, which returns the
    per-agent rewards (B, N) for the state after a step. Calling the instance runs ``compute``,
    checks its output (on the first ``check_calls`` calls, and on every call when ``debug`` is set
    or the environment variable ``ERL_SB3_DEBUG_REWARDS=1``) and sets dead agents' rewards to 0
    (with ``pays_on_death``, only those dead before the step).
    """

    name: ClassVar[str] = ""
    params: ClassVar[dict[str, Param]] = {}
    #: False for a reward with no dense signal: the trainer then runs EA-only.
    dense: ClassVar[bool] = True
    #: True for a reward that pays an agent on the step it is lost (a penalty): only agents that
    #: were already dead before the step get 0. Otherwise every agent dead after the step gets 0.
    pays_on_death: ClassVar[bool] = False
    check_calls: ClassVar[int] = 3
    #: The domains whose states ``compute`` reads (``("mopbs",)`` for the built-in dense rewards);
    #: None: any domain. MERL refuses a reward on a domain it does not name.
    domains: ClassVar[tuple[str, ...] | None] = None
    #: True for a reward that passes on the simulator's own rewards (``env``): only a domain that
    #: gives them (``Domain.has_env_rewards``) takes it.
    uses_env_rewards: ClassVar[bool] = False

    def __init__(self, debug: bool = False, **kwargs: Any) -> None:
        check_keys(f"reward {self.plugin_name!r}", kwargs, self.params)
        self.config = {
            k: p.validate(k, self.plugin_name, kwargs.get(k, p.default)) for k, p in self.params.items()
        }
        for key, value in self.config.items():
            setattr(self, key, value)
        self.debug = debug or os.environ.get("ERL_SB3_DEBUG_REWARDS") == "1"
        self._calls = 0

    @property
    def plugin_name(self) -> str:
        return self.name or type(self).__name__

    def compute(self, sim: Domain, prev: Any, actions: torch.Tensor, state: Any) -> torch.Tensor:
        """Per-agent rewards (B, N) for the transition ``prev --actions--> state``."""
        raise NotImplementedError

    def __call__(self, sim: Domain, prev: Any, actions: torch.Tensor, state: Any) -> torch.Tensor:
        try:
            out = self.compute(sim, prev, actions, state)
        except RewardError:
            raise
        except Exception as e:  # the plugin's own bug: name the plugin and step; the cause stays chained
            raise RewardError(
                f"reward {self.plugin_name!r} at step {state.t} raised {type(e).__name__}: {e}"
            ) from e
        # The shape is checked on every call (cheap): a (B, 1) output would broadcast to every agent.
        alive = sim.alive(state)
        wrong_shape = not isinstance(out, torch.Tensor) or out.shape != alive.shape
        if self.debug or self._calls < self.check_calls or wrong_shape:
            self.check(out, tuple(alive.shape), f"at step {state.t}")
        self._calls += 1
        paid = sim.alive(prev) if self.pays_on_death else alive
        return torch.where(paid, out, torch.zeros((), dtype=out.dtype, device=out.device))

    def team_reward(self, sim: Domain, prev: Any, state: Any, agent_rewards: torch.Tensor) -> torch.Tensor:
        """The env's scalar reward (B,) for a step: by default the sum of the per-agent rewards.

        A team reward whose sum over agents double counts (the global reward) overrides this.
        """
        return agent_rewards.sum(-1)

    def check(self, out: Any, shape: tuple[int, ...], where: str) -> None:
        """Raise :class:`RewardError` unless ``out`` is a finite floating tensor of ``shape``."""
        if not isinstance(out, torch.Tensor):
            raise RewardError(
                f"reward {self.plugin_name!r} {where} returned {type(out).__name__}, expected a tensor"
            )
        if not out.is_floating_point():
            raise RewardError(
                f"reward {self.plugin_name!r} {where} returned dtype {out.dtype}, expected floating"
            )
        if tuple(out.shape) != shape:
            raise RewardError(
                f"reward {self.plugin_name!r} {where} returned shape {tuple(out.shape)}, expected (B, N) = {shape}"
            )
        if bool(torch.isfinite(out.sum())):  # one pass, no mask: a nan or inf makes the sum one
            return
        bad = ~torch.isfinite(out)
        if bad.any():
            idx = bad.nonzero()[:5].tolist()
            raise RewardError(
                f"reward {self.plugin_name!r} {where} returned non-finite values "
                f"{out[bad][:5].tolist()} at (episode, agent) {idx}"
            )

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.config.items())
        return f"{type(self).__name__}({args})"


class FunctionReward(RewardFunction):
    """Wraps a plain callable ``fn(sim, prev, actions, state) -> (B, N)`` with the same checks."""

    def __init__(self, fn: Any, debug: bool = False) -> None:
        super().__init__(debug=debug)
        self.fn = fn
        self.name = getattr(fn, "__name__", type(fn).__name__)

    def compute(self, sim, prev, actions, state):  # noqa: D102 - see RewardFunction.compute
        return self.fn(sim, prev, actions, state)
