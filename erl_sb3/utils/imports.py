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
