"""``torch.compile`` where it pays, and the plain function where compiling fails."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import torch
import torch._dynamo

#: Dynamo's recompile limits while a :class:`CompiledOrPlain` runs: none.
UNLIMITED = 2**31 - 1


def warn_compile_failed(error: Exception, instead: str) -> None:
    """The one warning for a failed ``torch.compile`` (inductor needs a working C++ compiler on CPU,
    Triton on a GPU): what failed, and what runs ``instead``."""
    warnings.warn(f"torch.compile failed ({type(error).__name__}: {error}); {instead}", stacklevel=4)


class CompiledOrPlain:
    """``fn`` through ``torch.compile``; where compiling or running the compiled form fails, it
    warns once and calls ``fn`` from then on, so a missing compiler costs speed, not the run.

    Shapes are static (``dynamic=False``): each new shape compiles its own kernels, so the same
    shape always runs the same code, whatever the process saw before (a resumed run gives the same
    numbers as the uninterrupted one). For that, dynamo's recompile limit is lifted for these
    calls: past it (8 shapes or settings of one function) dynamo would run new ones eagerly, and
    a process that had compiled many (a test suite, a study in one process) would round
    differently from a fresh one."""

    def __init__(self, fn: Callable[..., Any], instead: str) -> None:
        self.fn, self.instead = fn, instead
        self._compiled: Callable[..., Any] | None = torch.compile(fn, dynamic=False)

    def __call__(self, *args: Any) -> Any:
        if self._compiled is not None:
            try:
                with torch._dynamo.config.patch(
                    recompile_limit=UNLIMITED, accumulated_recompile_limit=UNLIMITED
                ):
                    return self._compiled(*args)
            except Exception as e:
                warn_compile_failed(e, self.instead)
                self._compiled = None
        return self.fn(*args)
