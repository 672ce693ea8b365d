"""The one way a config names a class of its own: ``package.module:Attribute``."""

from __future__ import annotations

import importlib
from typing import Any


def import_object(spec: str) -> Any:
    """The object ``module:attr`` names; an ImportError says which part failed."""
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise ImportError(f"{spec!r} is not of the form 'package.module:Attribute'")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise ImportError(f"cannot load {spec!r}: {e}") from e


def make_plugin(spec: Any, table: dict[str, tuple[type | None, str]], base: type, key: str) -> Any:
    """An instance of ``base`` from ``spec``: a name in ``table`` ({name: (class or None, what it
    does)}), ``module:Class``, a subclass or an instance. A name whose class is None gives None."""
    if spec is None or isinstance(spec, base):
        return spec
    obj: Any = spec
    if isinstance(spec, str):
        if spec in table:
            obj = table[spec][0]
            if obj is None:
                return None
        elif ":" in spec:
            obj = import_object(spec)
        else:
            raise ValueError(f"{key}={spec!r} is invalid: {plugin_choices(table, base)}")
    if not (isinstance(obj, type) and issubclass(obj, base)):
        raise TypeError(
            f"{key}={spec!r} is {obj!r}, not a {base.__name__} subclass ({plugin_choices(table, base)})"
        )
    return obj()


def plugin_choices(table: dict[str, tuple[type | None, str]], base: type) -> str:
    """The valid values of a key that names one of ``table`` or a ``base`` subclass, for errors."""
    names = ", ".join(f"{name!r} ({doc})" for name, (_, doc) in table.items())
    return f"must be one of {names} or 'package.module:Class' naming a {base.__name__} subclass"
