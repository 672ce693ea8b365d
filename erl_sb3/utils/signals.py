"""SIGINT/SIGTERM as a request to stop at the next safe point: the one rule a run and an
experiment driver share."""

from __future__ import annotations

import signal
import time
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """The first SIGINT/SIGTERM sets ``signal`` (stop at the next safe point); a second one sets
    ``now`` and, with ``raise_on_second``, raises KeyboardInterrupt (stop at once: every run file
    is written atomically). The same signal again within a second is that first request delivered
    twice, as the kernel's parent-death signal comes, not a second one."""

    def __init__(self, raise_on_second: bool) -> None:
        self.raise_on_second = raise_on_second
        self.signal: int | None = None
        self.now = False
        self._first = 0.0
        self._old: dict[int, Any] = {}

    def install(self) -> None:
        self._old = {s: signal.signal(s, self._handle) for s in SIGNALS}

    def _handle(self, signum: int, frame: Any) -> None:
        t = time.monotonic()
        if self.signal is None:
            self.signal, self._first = signum, t
        elif signum != self.signal or t - self._first >= 1.0:
            self.now = True
            if self.raise_on_second:
                raise KeyboardInterrupt

    def restore(self) -> None:
        """Put the previous handlers back (safe to call twice)."""
        for s, handler in self._old.items():
            signal.signal(s, handler)
        self._old = {}
