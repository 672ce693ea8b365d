"""The one rule for torch's CPU threads per process, for the command line and Python alike."""

from __future__ import annotations

from typing import Any

import torch

from erl_sb3.utils.errors import ConfigError

#: ``threads=auto``: torch CPU threads per process. Measured on 2 cores (``python -m erl_sb3.bench
#: threads``): a second thread speeds an idle machine's evaluation up by at most 1.8x (population
#: 10^4) and slows it down 2-8x, at every size, while another process keeps one core busy; a MERL
#: generation of the default config takes 0.46 s with 1 thread and 0.38 s with 2 when idle, 0.42 s
#: and 3.2 s when loaded. Tiny per-step ops spin against each other: one thread is the robust choice.
AUTO_THREADS = 1


def resolve_threads(threads: Any) -> int | None:
    """``auto`` -> :data:`AUTO_THREADS`; an integer >= 1 as it is; None: torch's own default."""
    if threads == "auto":
        return AUTO_THREADS
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ConfigError(
            f"threads={threads!r} is invalid: expected auto, null (torch's default) or an integer >= 1"
        )
    return threads


def set_threads(threads: Any) -> None:
    """Set torch's CPU threads for this process from a ``threads`` config value."""
    n = resolve_threads(threads)
    if n is not None:
        torch.set_num_threads(n)
