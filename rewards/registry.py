"""Discovery of reward plugins through the ``erl_sb3.rewards`` entry-point group."""

from __future__ import annotations

import difflib
import re
import warnings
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


def _normalized(dist: str) -> str:
    return re.sub(r"[-_.]+", "-", dist).lower()


def _is_builtin(ep: EntryPoint) -> bool:
    return _normalized(_dist_name(ep)) == "erl-sb3"


def _by_distribution(spec: str) -> EntryPoint | None:
    """The entry point that ``dist:name`` names (a plugin distribution and its reward's name)."""
    dist, _, name = spec.partition(":")
    for ep in _entry_points().get(name, []):
        if _normalized(_dist_name(ep)) == _normalized(dist):
            return ep
    return None


def _choose(name: str, eps: list[EntryPoint]) -> EntryPoint:
    """The one entry point for ``name``: a built-in wins over a plugin that reuses its name (with
    a warning: the plugin stays reachable as ``dist:name``); two plugins under one name are refused."""
    if len(eps) == 1:
        return eps[0]
    builtin = [ep for ep in eps if _is_builtin(ep)]
    others = [f"'{_dist_name(ep)}:{name}'" for ep in eps if not _is_builtin(ep)]
    if builtin:
        warnings.warn(
            f"reward {name!r} is also registered by another distribution; the built-in is used. "
            f"Reach the other as {' or '.join(others)}",
            stacklevel=3,
        )
        return builtin[0]
    where = ", ".join(f"{ep.value} from {_dist_name(ep)}" for ep in eps)
    raise RewardPluginError(
        f"reward name {name!r} is registered more than once: {where}; name one as {' or '.join(others)}"
    )


def load_reward_class(name: str) -> type[RewardFunction]:
    """The plugin class registered as ``name``, ``distribution:name`` or ``package.module:Class``."""
    if ":" in name and (ep := _by_distribution(name)) is not None:
        return _load_entry_point(name, ep)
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
    return _load_entry_point(name, _choose(name, eps[name]))


def entry_point_of(name: str) -> EntryPoint | None:
    """The entry point a reward name (or ``dist:name``) resolves to; None for ``module:Class``."""
    if ":" in name:
        return _by_distribution(name)
    eps = _entry_points().get(name)
    return _choose(name, eps) if eps else None


def _load_entry_point(name: str, ep: EntryPoint) -> type[RewardFunction]:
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
