"""Command-line config composition: ``group=option``, ``a.b=value``, ``+a.c=value``.

``configs/<entry>.yaml`` is the base (``train.yaml`` for training). Its group keys (``reward``,
``scenario``) name an option file ``configs/<group>/<option>.yaml`` whose mapping replaces them.
An override's value is parsed as YAML. An unknown key, a value whose type does not match the
default's, or a missing group option is an error that names the key and what would be valid.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from erl_sb3.utils.config_files import (
    check_keys,
    config_dir,
    config_options,
    config_path,
    load_mapping,
    unknown_key_error,
)

GROUPS = ("reward", "scenario")


class ConfigError(ValueError):
    """A bad command-line override or config file."""


def _parse(raw: str) -> Any:
    try:
        return yaml.safe_load(raw)
    except yaml.YAMLError as e:
        raise ConfigError(f"cannot parse {raw!r} as YAML: {e}") from e


def _load(path: Path, group: str | None = None) -> dict[str, Any]:
    try:
        return load_mapping(path, group)
    except ValueError as e:
        raise ConfigError(str(e)) from e


def load_group(group: str, option: Any) -> dict[str, Any]:
    """The mapping that a ``group=option`` selects; a reward given as ``module:Class`` or a
    registered plugin name without a config file becomes ``{name: ..., <its parameters' defaults>}``."""
    if isinstance(option, Mapping):
        return dict(option)
    if not isinstance(option, str):
        raise ConfigError(f"{group}={option!r} is invalid: give the name of a {group} option")
    if option.endswith((".yaml", ".yml")):
        return _load(Path(option), group)
    if group == "reward":
        from erl_sb3.rewards import available_rewards, load_reward_class

        path = config_dir() / "reward" / f"{option}.yaml"
        if not path.exists() and (":" in option or option in available_rewards()):
            # A plugin without a config file: its declared defaults, so each is settable and shown.
            return {"name": option, **{k: p.default for k, p in load_reward_class(option).params.items()}}
    return _load(config_path(group, option), group)


def _flat_keys(cfg: Mapping[str, Any], prefix: str = "") -> list[str]:
    keys = []
    for k, v in cfg.items():
        keys.append(prefix + k)
        if isinstance(v, Mapping):
            keys += _flat_keys(v, prefix + k + ".")
    return keys


def dotted_items(cfg: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{``a.b.c``: value} for every leaf of ``cfg`` (an empty mapping is a leaf)."""
    out: dict[str, Any] = {}
    for key, value in cfg.items():
        if isinstance(value, Mapping) and value:
            out.update(dotted_items(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _type_ok(default: Any, value: Any) -> bool:
    if default is None or value is None:
        return True
    if isinstance(default, bool) or isinstance(value, bool):
        return isinstance(default, bool) and isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, int | float)
    if isinstance(default, int):
        return isinstance(value, int)
    if isinstance(default, Mapping):
        return isinstance(value, Mapping)
    if isinstance(default, list):
        return isinstance(value, list)
    return isinstance(value, type(default))


def set_key(cfg: dict[str, Any], dotted: str, value: Any, add: bool = False) -> None:
    """Set ``a.b.c`` in ``cfg``; unless ``add``, the key must exist and keep its type."""
    parts = dotted.split(".")
    node = cfg
    for i, part in enumerate(parts[:-1]):
        if part not in node or not isinstance(node[part], Mapping):
            if add and part not in node:
                node[part] = {}
            else:
                raise unknown_key_error("config", ".".join(parts[: i + 1]), _flat_keys(cfg))
        node = node[part]
    last = parts[-1]
    if not add and last not in node:
        raise unknown_key_error("config", dotted, _flat_keys(cfg))
    if add and last in node:
        raise ConfigError(f"+{dotted}: the key already exists (set it with {dotted}=...)")
    if not add and not _type_ok(node[last], value):
        raise ConfigError(
            f"{dotted}={value!r} has the wrong type: expected {type(node[last]).__name__} like the default {node[last]!r}"
        )
    node[last] = value


def compose(overrides: Iterable[str], entry: str = "train") -> dict[str, Any]:
    """The resolved config: ``configs/<entry>.yaml`` with groups loaded and overrides applied."""
    overrides = list(overrides)
    base = config_dir() / f"{entry}.yaml"
    if overrides and overrides[0].startswith("config="):
        # A whole resolved config (e.g. a tuning study's best.yaml) replaces the packaged base.
        base = Path(overrides.pop(0).split("=", 1)[1])
        if not base.exists():
            raise ConfigError(f"config={base}: no such file")
    cfg = _load(base)
    pending: list[tuple[str, Any, bool]] = []
    for item in overrides:
        if "=" not in item:
            raise ConfigError(
                f"override {item!r} is not key=value (e.g. reward=l1, seed=3, ea.population_size=20)"
            )
        key, raw = item.split("=", 1)
        add = key.startswith("+")
        key = key.lstrip("+")
        value = raw if key in GROUPS and ":" in raw else _parse(raw)
        if key in GROUPS and not add:
            if value in (None, ""):
                options = ", ".join(config_options(key))
                plugin = " or module:Class" if key == "reward" else ""
                raise ConfigError(f"{key}={raw} is empty: give one of {options}, a YAML file{plugin}")
            cfg[key] = value  # selected now, loaded below, before dotted overrides
        else:
            pending.append((key, value, add))
    for group in GROUPS:
        if cfg.get(group) is not None:
            cfg[group] = load_group(group, cfg[group])
    for key, value, add in pending:
        set_key(cfg, key, value, add=add)
    return cfg


def to_yaml(cfg: Mapping[str, Any]) -> str:
    return yaml.safe_dump(copy.deepcopy(dict(cfg)), sort_keys=False)


__all__ = [
    "GROUPS",
    "ConfigError",
    "check_keys",
    "compose",
    "dotted_items",
    "load_group",
    "set_key",
    "to_yaml",
]
