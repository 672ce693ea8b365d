"""The one way a config names a class of its own: ``package.module:Attribute``."""

from __future__ import annotations

import importlib
import pkgutil
import sys
import warnings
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


_warned: set[str] = set()


def moved(old: str, new: str, name: str) -> Any:
    """``name`` of the module ``new``, asked for under its old module ``old``: a module's
    ``__getattr__`` (PEP 562) that keeps an old import working and warns once with the new name."""
    if name.startswith("__"):  # the import system's own questions (__path__, ...)
        raise AttributeError(f"module {old!r} has no attribute {name!r}")
    if old not in _warned:
        _warned.add(old)
        warnings.warn(f"{old}.{name} moved to {new}: import it from there", DeprecationWarning, stacklevel=3)
    return getattr(importlib.import_module(new), name)


def alias_package(old: str, new: str) -> None:
    """Make the package ``old`` (called from its ``__init__``: an old name) give ``new``'s modules,
    the same module objects: ``import old.x`` is ``import new.x``."""
    package = importlib.import_module(new)
    for info in pkgutil.iter_modules(package.__path__):
        module = importlib.import_module(f"{new}.{info.name}")
        sys.modules[f"{old}.{info.name}"] = module
        setattr(sys.modules[old], info.name, module)
