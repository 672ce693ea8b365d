"""The one shape of every ``python -m erl_sb3.<command>`` entry point."""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Sequence
from typing import Any

from erl_sb3.utils.errors import ReportedError
from erl_sb3.utils.memory import retain_freed_memory

#: What a bad command line raises (ConfigError, ConfigKeyError and RewardPluginError included):
#: reported as "error: ..." with exit status 2, never as a traceback.
USER_ERRORS = (ValueError, KeyError, TypeError, ImportError, FileNotFoundError, FileExistsError)


def run_cli(
    doc: str,
    argv: Sequence[str] | None,
    parse: Callable[[list[str]], Any],
    run: Callable[[Any], int | None],
    stopped: str = "{}",
    options: Callable[[], str] | None = None,
) -> int:
    """``--help`` prints ``doc`` and what ``options()`` lists (keys, groups, choices); ``parse(argv)`` checks the input (its user errors exit 2); then
    ``run(parsed)`` does the work, outside that net (but for an :class:`ReportedError`) so that real
    bugs keep their tracebacks. A
    stop by SIGINT/SIGTERM (checkpoints written) prints ``stopped`` and exits with the stop's
    ``exit_status`` (0 for a single run, 128 + the signal for an experiment)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if {"-h", "--help"} & set(argv):
        print(plain_text(doc).rstrip("\n"))
        if options is not None:
            print("\n" + options().rstrip("\n"))
        return 0
    try:
        parsed = parse(argv)
    except USER_ERRORS as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    retain_freed_memory()  # a command's large evaluations reuse their memory (erl_sb3.utils.memory)
    try:
        return run(parsed) or 0
    except ReportedError as e:
        print(f"error: {e}", file=sys.stderr)
        return e.exit_status
    except KeyboardInterrupt as e:
        print(stopped.format(e), file=sys.stderr)
        return getattr(e, "exit_status", 0)


def plain_text(doc: str) -> str:
    """A docstring without its reST markup, for a terminal: ``:func:`~a.b.f``` -> ``f``,
    double backticks dropped."""
    doc = re.sub(
        r":[a-z]+:`(~?)([^`<]*?)(?: <[^>]*>)?`", lambda m: m[2].split(".")[-1] if m[1] else m[2], doc
    )
    return doc.replace("``", "")
