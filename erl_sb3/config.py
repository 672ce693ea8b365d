"""Command-line config composition, in Hydra's override grammar: ``group=option``, ``a.b=value``,
``+a.c=value`` (add), ``++a.c=value`` (add or override), ``~a.c`` (delete) and ``config=file``.

``configs/<entry>.yaml`` is the base (``train.yaml`` for training); ``config=<file>`` (anywhere on
the line) replaces it with a whole resolved config. Its group keys (``reward``, ``scenario``) name
an option file ``configs/<group>/<option>.yaml`` whose mapping replaces them. A preset key
(``learner``) names an option file whose keys (any but group and preset keys; ``learner=critic``
sets ``merl.*``, ``dqn.*`` and ``ea.init`` ones) are set over the base's values,
before the command line's ``a.b=value`` overrides; a ``config=<file>`` has its presets applied
already, so only a preset given on the command line is applied over it. Values and files are
parsed by OmegaConf (YAML 1.2 numbers: ``3e-4`` is a float), and ``${a.b}`` interpolations are
resolved once everything is composed. An unknown key, a value whose type does not match the
default's, or a missing group option is an error that names the key and what would be valid.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from erl_sb3.utils.config_files import (
    check_keys,
    config_dir,
    config_options,
    config_path,
    load_mapping,
    unknown_key_error,
)
from erl_sb3.utils.errors import ConfigError

GROUPS = ("reward", "scenario")
#: Keys that name a preset: an option file ``configs/<key>/<option>.yaml`` of other keys' values,
#: applied in this order. A ``domain`` option may also choose the groups' options (its default
#: scenario and reward), which the command line's ``scenario=`` and ``reward=`` override.
PRESETS = ("domain", "learner")


#: Old names of keys, each still taken for its new, domain-neutral one.
KEY_ALIASES = {"stop_at_g": "stop_at_fitness"}


def canonical(key: str) -> str:
    """A dotted key under its current name (:data:`KEY_ALIASES`)."""
    head, dot, rest = key.partition(".")
    return KEY_ALIASES.get(head, head) + dot + rest


def parse_value(raw: str) -> Any:
    """An override's value, parsed as OmegaConf's dotlist parses it: YAML with 1.2 numbers
    (``3e-4``, ``1e4`` are floats); an ``${...}`` interpolation stays text until :func:`compose`
    resolves it."""
    try:
        return OmegaConf.to_container(OmegaConf.from_dotlist([f"value={raw}"]), resolve=False)["value"]
    except (yaml.YAMLError, OmegaConfBaseException) as e:
        raise ConfigError(f"cannot parse {raw!r} as a value: {str(e).splitlines()[0]}") from e


def _interpolated(value: Any) -> bool:
    return isinstance(value, str) and "${" in value


def resolve(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``cfg`` with every ``${a.b}`` interpolation replaced by the value it names (OmegaConf)."""
    try:
        return OmegaConf.to_container(OmegaConf.create(dict(cfg)), resolve=True)
    except OmegaConfBaseException as e:
        raise ConfigError(f"cannot resolve an interpolation: {str(e).splitlines()[0]}") from e


def _load(path: Path, group: str | None = None) -> dict[str, Any]:
    try:
        return load_mapping(path, group)
    except ValueError as e:
        raise ConfigError(str(e)) from e


def load_group(group: str, option: Any, domain: str = "mopbs") -> dict[str, Any]:
    """The mapping that a ``group=option`` selects; a reward given as ``module:Class`` or a
    registered plugin name without a config file becomes ``{name: ..., <its parameters' defaults>}``.
    A scenario of another ``domain`` than MOP-BS is what its ``scenario_option`` makes of the name
    (VMAS: ``configs/vmas/<option>.yaml``, or any of its scenarios with VMAS's defaults)."""
    if isinstance(option, Mapping):
        return dict(option)
    if (
        group == "scenario"
        and domain != "mopbs"
        and isinstance(option, str)
        and not option.endswith((".yaml", ".yml"))
    ):
        from erl_sb3.domains import domain_class

        try:
            return domain_class(domain).scenario_option(option)
        except ValueError as e:
            raise ConfigError(str(e)) from None
    if not isinstance(option, str):
        raise ConfigError(
            f"{group}={option!r} is invalid: give one of the {group} options {config_options(group)} or a YAML file"
        )
    if option.endswith((".yaml", ".yml")):
        return _load(Path(option), group)
    if group == "reward":
        from erl_sb3.rewards import available_rewards, load_reward_class

        path = config_dir() / "reward" / f"{option}.yaml"
        if not path.exists() and (":" in option or option in available_rewards()):
            # A plugin without a config file: its declared defaults, so each is settable and shown.
            return {"name": option, **{k: p.default for k, p in load_reward_class(option).params.items()}}
    return _load(config_path(group, option), group)


def apply_preset(cfg: dict[str, Any], preset: str, option: Any) -> None:
    """Set in ``cfg`` every key that ``preset=option`` gives (an option file, as :func:`load_group`
    finds it). Each must be a key of the base with its type; a group or preset key is refused (a
    domain's groups are chosen before, by :func:`compose`)."""
    try:
        values = load_group(preset, option)
    except ValueError as e:
        raise ConfigError(str(e)) from e
    if preset == "domain":
        values = {k: v for k, v in values.items() if k not in GROUPS}
    values = dotted_items(values)
    for key, value in values.items():
        if key.split(".")[0] in (*GROUPS, *PRESETS):
            raise ConfigError(
                f"{preset}={option}: a {preset} option cannot set {key!r} (select it on its own)"
            )
        try:
            set_key(cfg, key, value)
        except (ConfigError, KeyError) as e:
            raise ConfigError(f"{preset}={option}: {e}") from e


def check_integer(name: str, value: Any, low: int) -> int:
    """``value`` if it is an integer >= ``low`` (a bool is not); else a ConfigError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{name}={value!r} is invalid: expected an integer >= {low}")
    return value


def _flat_keys(cfg: Mapping[str, Any]) -> list[str]:
    """Every dotted key of ``cfg``, inner mappings included (``ea`` and ``ea.elites``)."""
    leaves = dotted_items(cfg)
    return sorted({".".join(k.split(".")[: i + 1]) for k in leaves for i in range(k.count(".") + 1)})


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


def _parent(cfg: dict[str, Any], dotted: str, add: bool) -> tuple[dict[str, Any], str]:
    """The mapping that holds ``a.b.c``'s last part (made on the way when ``add``), and that part."""
    parts = dotted.split(".")
    node = cfg
    for i, part in enumerate(parts[:-1]):
        if part not in node or not isinstance(node[part], Mapping):
            if add and part not in node:
                node[part] = {}
            else:
                raise unknown_key_error("config", ".".join(parts[: i + 1]), _flat_keys(cfg))
        node = node[part]
    return node, parts[-1]


#: Keys that take values of several types (``threads``: auto, an integer or null; ``dqn.compile``
#: and ``merl.distill_compile``: auto, true or false), checked by their own validators instead of
#: against the default's type.
SEVERAL_TYPES = {"threads", "dqn.compile", "merl.distill_compile"}


def check_type(dotted: str, default: Any, value: Any) -> None:
    """Raise unless ``value`` has the type of the key's ``default``."""
    if dotted not in SEVERAL_TYPES and not _type_ok(default, value):
        raise ConfigError(
            f"{dotted}={value!r} has the wrong type: expected {type(default).__name__} like the default {default!r}"
        )


def set_key(cfg: dict[str, Any], dotted: str, value: Any, add: bool = False, force: bool = False) -> None:
    """Set ``a.b.c`` in ``cfg``: an existing key keeps its type (an ``${...}`` interpolation is
    checked once resolved); ``add`` (``+``) makes a new key, ``force`` (``++``) either."""
    node, last = _parent(cfg, dotted, add or force)
    if last not in node and not (add or force):
        raise unknown_key_error("config", dotted, _flat_keys(cfg))
    if add and last in node:
        raise ConfigError(f"+{dotted}: the key already exists (set it with {dotted}=... or ++{dotted}=...)")
    if last in node and not _interpolated(value):
        check_type(dotted, node[last], value)
    node[last] = value


def delete_key(cfg: dict[str, Any], dotted: str) -> None:
    """Remove ``a.b.c`` (``~a.b.c``) from ``cfg``; it must exist."""
    node, last = _parent(cfg, dotted, add=False)
    if last not in node:
        raise unknown_key_error("config", dotted, _flat_keys(cfg))
    del node[last]


def _get(cfg: Mapping[str, Any], dotted: str) -> Any:
    node: Any = cfg
    for part in dotted.split("."):
        node = node[part]
    return node


def _split(overrides: list[str], entry: str) -> tuple[Path, list[str]]:
    """The base config file (``config=<file>`` anywhere on the line, or ``configs/<entry>.yaml``)
    and the other overrides."""
    files = [o.split("=", 1)[1] for o in overrides if o.startswith("config=")]
    if len(files) > 1:
        raise ConfigError(f"config= is given {len(files)} times ({files}): give one base config")
    base = Path(files[0]) if files else config_dir() / f"{entry}.yaml"
    if files and not base.exists():
        raise ConfigError(f"config={base}: no such file")
    return base, [o for o in overrides if not o.startswith("config=")]


def _parse_override(item: str) -> tuple[str, str, str, Any]:
    """(how: "=", "+", "++" or "~", key, raw value, parsed value) of one command-line override; a
    group's ``module:Class`` stays text."""
    if item.startswith("~"):
        key, _, raw = item[1:].partition("=")
        if raw:
            raise ConfigError(f"{item}: ~ deletes a key and takes no value (write ~{key})")
        return "~", canonical(key), "", None
    if "=" not in item:
        raise ConfigError(
            f"override {item!r} is not key=value (e.g. reward=l1, seed=3, ea.population_size=20)"
        )
    key, raw = item.split("=", 1)
    how = "++" if key.startswith("++") else "+" if key.startswith("+") else "="
    key = canonical(key.lstrip("+"))
    return how, key, raw, raw if key in GROUPS and ":" in raw else parse_value(raw)


def compose(overrides: Iterable[str], entry: str = "train") -> dict[str, Any]:
    """The resolved config: the base with groups loaded, overrides applied, interpolations resolved."""
    base, overrides = _split(list(overrides), entry)
    cfg = _load(base)
    required = set(dotted_items({k: v for k, v in cfg.items() if k not in GROUPS}))
    # A whole config (config=<file>) has its presets applied already; the base's are applied now.
    presets = {} if base != config_dir() / f"{entry}.yaml" else {k: cfg[k] for k in PRESETS if k in cfg}
    pending: list[tuple[str, str, Any]] = []  # (how: "=", "+", "++" or "~", key, value)
    given: set[str] = set()  # the groups the command line selects
    for item in overrides:
        how, key, raw, value = _parse_override(item)
        if how == "~":
            pending.append(("~", key, None))
        elif key in GROUPS and how != "+":
            if value in (None, ""):
                options = ", ".join(config_options(key))
                plugin = " or module:Class" if key == "reward" else ""
                raise ConfigError(f"{key}={raw} is empty: give one of {options}, a YAML file{plugin}")
            cfg[key] = value  # selected now, loaded below, before dotted overrides
            given.add(key)
        elif key in PRESETS and how == "=" and key in cfg:
            cfg[key] = presets[key] = value  # applied below, before dotted overrides
        else:
            pending.append((how, key, value))
    if presets.get("domain") is not None:  # the domain's own scenario and reward, unless given
        try:
            chosen = load_group("domain", presets["domain"])
        except ValueError as e:
            raise ConfigError(str(e)) from None
        cfg.update({g: chosen[g] for g in GROUPS if g in chosen and g not in given})
    for group in GROUPS:
        if cfg.get(group) is not None:
            cfg[group] = load_group(group, cfg[group], cfg.get("domain") or "mopbs")
    for preset, option in presets.items():
        if option is not None:
            apply_preset(cfg, preset, option)
    interpolated: dict[str, Any] = {}  # key -> the default its resolved value must match
    for how, key, value in pending:
        if how == "~":
            if key in required or any(r.startswith(f"{key}.") for r in required):
                raise ConfigError(f"~{key}: {entry} needs this key; set it with {key}=... instead")
            delete_key(cfg, key)
            continue
        if _interpolated(value) and key in dotted_items(cfg):
            interpolated[key] = _get(cfg, key)
        set_key(cfg, key, value, add=how == "+", force=how == "++")
    cfg = resolve(cfg)
    for key, default in interpolated.items():
        check_type(key, default, _get(cfg, key))
    return cfg


def to_yaml(cfg: Mapping[str, Any]) -> str:
    return yaml.safe_dump(copy.deepcopy(dict(cfg)), sort_keys=False)


def config_help(entry: str, groups: Sequence[str] = ()) -> str:
    """The help text of a command composed from ``configs/<entry>.yaml``: the file itself (every key,
    its default and its comment) and the options of each config group."""
    lines = [f"Keys (configs/{entry}.yaml; set with key=value, a.b=value, +new.key=value, ~a.b):", ""]
    lines += [line for line in (config_dir() / f"{entry}.yaml").read_text().splitlines() if line.strip()]
    for group in groups:
        lines += ["", f"{group}=<option>: {', '.join(group_options(group))}, or a YAML file"]
    if "scenario" in groups:
        from erl_sb3.domains import DOMAINS, domain_class

        lines += [f"scenario=<option> with domain={name}: {domain_class(name).scenario_help()}"
                  for name in DOMAINS if name != "mopbs"]  # fmt: skip
    return "\n".join(lines)


def group_options(group: str) -> list[str]:
    """The options of a config group; for rewards also every registered plugin (and module:Class)."""
    options = config_options(group)
    if group == "reward":
        from erl_sb3.rewards import available_rewards

        options = sorted({*options, *available_rewards()}) + ["package.module:Class"]
    return options


__all__ = [
    "GROUPS",
    "PRESETS",
    "ConfigError",
    "check_integer",
    "check_keys",
    "compose",
    "config_help",
    "dotted_items",
    "delete_key",
    "load_group",
    "parse_value",
    "resolve",
    "set_key",
    "to_yaml",
]
