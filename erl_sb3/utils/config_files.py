"""Where the packaged YAML configs live, how an option file is read, and the one error for an
unknown key."""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException


def config_dir() -> Path:
    """The ``configs/`` folder, shipped inside the package as ``erl_sb3.configs``."""
    return Path(str(resources.files("erl_sb3.configs")))


def tuning_dir() -> Path:
    """The ``tuning/`` folder of search spaces, shipped as ``erl_sb3.tuning``."""
    return Path(str(resources.files("erl_sb3.tuning")))


def config_options(group: str) -> list[str]:
    """Names of the options of a config group, e.g. ``['paper', 'random', ...]`` for scenario."""
    return sorted(p.stem for p in (config_dir() / group).glob("*.yaml"))


def config_path(group: str, option: str) -> Path:
    """Path of ``configs/<group>/<option>.yaml``; a clear error lists the valid options."""
    path = config_dir() / group / f"{option}.yaml"
    if not path.exists():
        options = config_options(group)
        close = difflib.get_close_matches(option, options, n=3)
        hint = f" Did you mean {close}?" if close else ""
        raise ValueError(f"unknown {group} {option!r}: valid options are {options}.{hint}")
    return path


def _merged(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``update``'s values; where both hold a mapping, merged key by key."""
    out = dict(base)
    for key, value in update.items():
        both = isinstance(value, Mapping) and isinstance(out.get(key), Mapping)
        out[key] = _merged(out[key], value) if both else value
    return out


def read_yaml(path: Path) -> dict[str, Any]:
    """The mapping in the YAML file ``path``, read as OmegaConf reads it (YAML 1.2 numbers: ``1e-4``
    is a float; ``${...}`` kept as text)."""
    try:
        text = Path(path).read_text()
        data = yaml.safe_load(text)  # YAML 1.1 first: OmegaConf gives no clear error for a scalar file
    except yaml.YAMLError as e:
        raise ValueError(f"{path} is not valid YAML: {e}") from e
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path} cannot be read: {e}") from e
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ValueError(f"{path} must hold a mapping, got {type(data).__name__}")
    try:
        return OmegaConf.to_container(OmegaConf.create(text), resolve=False)
    except (yaml.YAMLError, OmegaConfBaseException) as e:
        raise ValueError(f"{path} is not a valid config: {str(e).splitlines()[0]}") from e


def load_mapping(path: Path, group: str | None = None, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The mapping in the YAML file ``path``. In an option file of ``group``, ``extends: <option>``
    first loads that option of the same group; the file's own keys replace its values, and nested
    mappings (``random_tasks``, ``current``) merge key by key."""
    data = dict(read_yaml(path))
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if group is None:
        raise ValueError(f"{path}: 'extends' works only in the option files of a config group")
    if str(parent) in _seen:
        raise ValueError(f"{path}: 'extends: {parent}' loops back through {list(_seen)}")
    return _merged(load_mapping(config_path(group, str(parent)), group, (*_seen, str(parent))), data)


class ConfigKeyError(KeyError):
    """An unknown config or scenario key; prints its message without KeyError's quoting."""

    def __str__(self) -> str:
        return str(self.args[0])


#: Up to this many valid keys, an unknown-key error lists them all; past it, the closest and --help.
LIST_KEYS = 12


def unknown_key_error(where: str, key: str, valid: Iterable[str]) -> ConfigKeyError:
    """An error naming the bad key and its nearest valid keys; all valid keys when they are few,
    else where to find them (``--help``)."""
    valid = sorted(valid)
    close = difflib.get_close_matches(str(key), valid, n=3, cutoff=0.5)
    hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    rest = f"Valid keys: {valid}" if len(valid) <= LIST_KEYS else f"--help lists all {len(valid)} valid keys"
    return ConfigKeyError(f"unknown key {key!r} in {where}.{hint} {rest}")


def check_keys(where: str, given: Iterable[str], valid: Iterable[str]) -> None:
    """Raise :func:`unknown_key_error` for the first key of ``given`` not in ``valid``."""
    valid = list(valid)
    for key in given:
        if key not in valid:
            raise unknown_key_error(where, key, valid)
