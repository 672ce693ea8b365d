"""Moved to :mod:`erl_sb3.domains.mopbs.homing` (MOP-BS's own): this name keeps old imports working."""

from typing import Any

from erl_sb3.utils.imports import moved


def __getattr__(name: str) -> Any:
    return moved(__name__, "erl_sb3.domains.mopbs.homing", name)
