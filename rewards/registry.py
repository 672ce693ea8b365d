"""Discovery of reward plugins through the ``erl_sb3.rewards`` entry-point group."""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from erl_sb3.rewards.base import FunctionReward, RewardFunction

from erl_sb3.utils.imports import import_object

GROUP = "erl_sb3.rewards"

RewardSpec = str | Mapping[str, Any] | RewardFunction | type[RewardFunction] | None


class RewardPluginError(ImportError):
    """A reward plugin could not be found or loaded."""


def _entry_points() -> dict[str, list[EntryPoint]]:
    found: dict[str, list[EntryPoint]] = {}
    for ep in entry_points(group=GROUP):
        bucket = found.setdefault(ep.name, [])
        # An editable install can expose one distribution twice; count it once.
        if all(e.value != ep.value for e in bucket):
            bucket.append(ep)
    return found


def available_rewards() -> list[str]:
    """Names of every registered reward plugin, built-in or third-party."""
    return sorted(_entry_points())


def _dist_name(ep: EntryPoint) -> str:
    return ep.dist.name if ep.dist is not None else "unknown distribution"


def load_reward_class(name: str) -> type[RewardFunction]:
    """The plugin class registered as ``name``, or ``package.module:Class``."""
    if ":" in name:
        try:
            obj = import_object(name)
        except ImportError as e:
            raise RewardPluginError(f"reward: {e}") from e
        if callable(obj) and not isinstance(obj, type):
            return _function_plugin(name, obj)
        return _check_class(name, obj)
    eps = _entry_points()
    if name not in eps:
        close = difflib.get_close_matches(name, eps, n=3)
        hint = f" Did you mean {close}?" if close else ""
        raise RewardPluginError(
            f"unknown reward {name!r}: available rewards are {sorted(eps)}.{hint} "
            "(or give 'package.module:Class')"
        )
    if len(eps[name]) > 1:
        where = ", ".join(f"{ep.value} from {_dist_name(ep)}" for ep in eps[name])
        raise RewardPluginError(f"reward name {name!r} is registered more than once: {where}")
    ep = eps[name][0]
    try:
        cls = ep.load()
    except Exception as e:
        raise RewardPluginError(
            f"reward plugin {name!r} ({ep.value}) from distribution {_dist_name(ep)!r} failed to import: "
            f"{type(e).__name__}: {e}"
        ) from e
    return _check_class(name, cls)


def _function_plugin(name: str, fn: Any) -> type[RewardFunction]:
    """A plain function ``fn(sim, prev, actions, state)`` named as ``module:function``, as a plugin
    class without parameters, so that the command line and configs take it like any other."""

    class Plugin(FunctionReward):
        def __init__(self, debug: bool = False) -> None:
            super().__init__(fn, debug=debug)

    Plugin.name = name
    return Plugin


def _check_class(name: str, cls: Any) -> type[RewardFunction]:
    if not (isinstance(cls, type) and issubclass(cls, RewardFunction)):
        raise RewardPluginError(
            f"reward {name!r} resolved to {cls!r}, which is not a RewardFunction subclass"
        )
    return cls


def make_reward(spec: RewardSpec, default: str = "global") -> RewardFunction:
    """A reward instance from a name, ``module:Class``, ``{name: l1, dist_opt: ...}``, a class,
    an instance (returned as is) or a plain callable ``fn(sim, prev, actions, state)``."""
    if spec is None:
        spec = default
    if isinstance(spec, RewardFunction):
        return spec
    if isinstance(spec, type) and issubclass(spec, RewardFunction):
        return spec()
    if isinstance(spec, str):
        return load_reward_class(spec)()
    if isinstance(spec, Mapping):
        params = dict(spec)
        name = params.pop("name", None)
        if not isinstance(name, str):
            raise ValueError(
                f"a reward mapping needs a 'name' (one of {available_rewards()}), got {dict(spec)}"
            )
        return load_reward_class(name)(**params)
    if callable(spec):
        return FunctionReward(spec)
    raise TypeError(
        f"cannot make a reward from {spec!r}: give a name {available_rewards()}, 'module:Class', "
        "a mapping with 'name', a RewardFunction or a callable"
    )
