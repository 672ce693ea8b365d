"""Scenario: the geometry and rules of one MOP-BS problem, loaded from YAML and validated."""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from erl_sb3.utils.config_files import check_keys, config_path, load_mapping

#: The action spaces a scenario can give its robots (``actions:``).
ACTIONS = ("moves", "heading")


@dataclasses.dataclass(frozen=True)
class RandomTasks:
    """Task positions drawn per episode: uniform radius and bearing (degrees) around the base.

    ``sort_by_bearing`` numbers the drawn tasks by increasing bearing. The set of tasks is the
    same; only their order in the state and observation changes, so task k has a consistent
    meaning (the k-th from the right) instead of an arbitrary one.
    """

    n_tasks: int = 4
    radius: tuple[float, float] = (25000.0, 35000.0)
    bearing: tuple[float, float] = (-90.0, 90.0)
    sort_by_bearing: bool = False


@dataclasses.dataclass(frozen=True)
class Current:
    """Ocean current: drift per step = velocity + gradient @ (position - base) / comm_range.

    ``gradient`` (2x2) makes a simple linear spatial field (shear or vortex); all zeros is a
    constant drift.
    """

    velocity: tuple[float, float] = (0.0, 0.0)
    gradient: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))


@dataclasses.dataclass(frozen=True)
class Scenario:
    """All parameters of a MOP-BS scenario; defaults are the paper scenario."""

    base: tuple[float, float] = (0.0, 0.0)
    tasks: tuple[tuple[float, float], ...] | None = None
    n_agents: int = 4
    comm_range: float = 20000.0
    speed: float = 1000.0
    task_radius: float = 1000.0
    horizon: int = 100
    obs_scale: float = 30000.0
    obs_task_flags: bool = False
    obs_task_positions: bool = False
    obs_nearest_task: bool = False
    obs_time: bool = False
    random_tasks: RandomTasks | None = None
    current: Current | None = None
    #: ``moves``: one of the 8 compass moves per robot and step; ``heading``: one angle in radians
    #: per robot, along which it moves ``speed`` (the paper's continuous future work).
    actions: str = "moves"

    @property
    def n_tasks(self) -> int:
        return self.random_tasks.n_tasks if self.random_tasks is not None else len(self.tasks or ())

    @property
    def obs_columns(self) -> dict[str, int]:
        """The first column of each part of the observation, in the order
        :meth:`~erl_sb3.domains.mopbs.core.MOPBSSimulator.observe` writes them (the agents' x, y and alive
        flag, agent after agent; then, where observed, the task flags, the task positions, each
        agent's nearest open task and the remaining time), and ``end``, the observation's size."""
        n, k = self.n_agents, self.n_tasks
        widths = {"agents": 3 * n, "task_flags": k * self.obs_task_flags,
                  "task_positions": 2 * k * self.obs_task_positions,
                  "nearest_task": 2 * n * self.obs_nearest_task, "time": int(self.obs_time)}  # fmt: skip
        columns, start = {}, 0
        for part, width in widths.items():
            columns[part], start = start, start + width
        return {**columns, "end": start}

    @property
    def obs_dim(self) -> int:
        return self.obs_columns["end"]

    @property
    def task_reach(self) -> float:
        """The farthest from the base a task lies (a random one can lie)."""
        if self.random_tasks is not None:
            return self.random_tasks.radius[1]
        return max(math.dist(t, self.base) for t in self.tasks)

    @property
    def max_global_reward(self) -> int:
        return self.n_tasks + self.n_agents

    def to_dict(self) -> dict[str, Any]:
        """Plain-YAML form (lists, no tuples), which :func:`make_scenario` reads back."""
        return _plain(dataclasses.asdict(self))

    def __post_init__(self) -> None:
        _validate(self)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def _fail(key: str, value: Any, valid: str) -> None:
    raise ValueError(f"scenario.{key}={value!r} is invalid: {valid}")


def _point(key: str, value: Any) -> tuple[float, float]:
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    ):
        _fail(key, value, "expected a 2-D point [x, y] of finite numbers")
    return (float(value[0]), float(value[1]))


def _range(key: str, value: Any) -> tuple[float, float]:
    lo, hi = _point(key, value)
    if lo > hi:
        _fail(key, value, "expected [low, high] with low <= high")
    return lo, hi


def _validate(s: Scenario) -> None:
    for key in ("comm_range", "speed", "task_radius", "obs_scale"):
        value = getattr(s, key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            _fail(key, value, "must be a number > 0")
    for key in ("n_agents", "horizon"):
        value = getattr(s, key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            _fail(key, value, "must be an integer >= 1")
    if s.actions not in ACTIONS:
        _fail("actions", s.actions, f"choose one of {', '.join(ACTIONS)}")
    for key in ("obs_task_flags", "obs_task_positions", "obs_nearest_task", "obs_time"):
        if not isinstance(getattr(s, key), bool):
            _fail(key, getattr(s, key), "expected true or false")
    if s.random_tasks is None:
        if s.tasks is None:
            _fail("tasks", None, "give a list of [x, y] task positions, or random_tasks")
        if s.n_tasks < 1:
            _fail("tasks", list(s.tasks), "need at least one task")
        far = [t for t in s.tasks if math.dist(t, s.base) > s.comm_range]
        if not far:
            warnings.warn(
                f"every task lies within comm_range={s.comm_range} of the base: "
                "no relay is needed, so the scenario does not test connectivity",
                stacklevel=4,
            )
    else:
        rt = s.random_tasks
        if isinstance(rt.n_tasks, bool) or not isinstance(rt.n_tasks, int) or rt.n_tasks < 1:
            _fail("random_tasks.n_tasks", rt.n_tasks, "must be an integer >= 1")
        if rt.radius[0] < 0:
            _fail("random_tasks.radius", list(rt.radius), "radii must be >= 0")
        if not isinstance(rt.sort_by_bearing, bool):
            _fail("random_tasks.sort_by_bearing", rt.sort_by_bearing, "expected true or false")


def _build_sub(cls: type, key: str, value: Any) -> Any:
    if value is None or isinstance(value, cls):
        return value
    names = [f.name for f in dataclasses.fields(cls)]
    if not isinstance(value, Mapping):
        _fail(key, value, f"expected a mapping with keys {names}")
    check_keys(f"scenario.{key}", value, names)
    out = dict(value)
    if cls is RandomTasks:
        for k in ("radius", "bearing"):
            if k in out:
                out[k] = _range(f"{key}.{k}", out[k])
    else:
        if "velocity" in out:
            out["velocity"] = _point(f"{key}.velocity", out["velocity"])
        if "gradient" in out:
            g = out["gradient"]
            if not isinstance(g, list | tuple) or len(g) != 2:
                _fail(f"{key}.gradient", g, "expected a 2x2 matrix [[a, b], [c, d]]")
            out["gradient"] = tuple(_point(f"{key}.gradient", row) for row in g)
    return cls(**out)


def make_scenario(
    spec: str | Path | Mapping[str, Any] | Scenario | None = None, **overrides: Any
) -> Scenario:
    """Build a Scenario from a name in ``configs/scenario/``, a YAML path, a mapping or a Scenario.

    Keyword overrides replace single keys, e.g. ``make_scenario("paper", horizon=50)``.
    """
    if isinstance(spec, Scenario):
        data = spec.to_dict()
    elif spec is None:
        data = {}
    elif isinstance(spec, Mapping):
        data = dict(spec)
    else:
        path = Path(spec)
        if not (path.suffix in (".yaml", ".yml") and path.exists()):
            path = config_path("scenario", str(spec))
        data = load_mapping(path, "scenario")
    data.update(overrides)
    check_keys("scenario", data, [f.name for f in dataclasses.fields(Scenario)])
    if "base" in data:
        data["base"] = _point("base", data["base"])
    if data.get("tasks") is not None:
        tasks = data["tasks"]
        if not isinstance(tasks, list | tuple):
            _fail("tasks", tasks, "expected a list of 2-D points [[x, y], ...]")
        data["tasks"] = tuple(_point(f"tasks[{i}]", t) for i, t in enumerate(tasks))
    data["random_tasks"] = _build_sub(RandomTasks, "random_tasks", data.get("random_tasks"))
    data["current"] = _build_sub(Current, "current", data.get("current"))
    return Scenario(**data)
