"""The one base of the errors every command reports in one line, below everything that raises them."""

from __future__ import annotations

from typing import ClassVar


class ConfigError(ValueError):
    """A bad command-line override or config file."""


class ReportedError(Exception):
    """An error that is not a bug and shows only once the work runs: bad input (a reward plugin
    that returns NaN, a saved file that cannot be read as data; exit status 2) or a machine that
    fails the run (a full disk; exit status 1). Every command reports it in one line."""

    exit_status: ClassVar[int] = 2
