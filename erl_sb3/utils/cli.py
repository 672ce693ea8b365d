"""The one shape of every ``python -m erl_sb3.<command>`` entry point."""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Sequence
from typing import Any

from erl_sb3.utils.errors import ReportedError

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


def config_help(entry: str, groups: Sequence[str] = ()) -> str:
    """The help text of a command composed from ``configs/<entry>.yaml``: the file itself (every key,
    its default and its comment) and the options of each config group."""
    from erl_sb3.utils.config_files import config_dir

    lines = [f"Keys (configs/{entry}.yaml; set with key=value, a.b=value, +new.key=value, ~a.b):", ""]
    lines += [line for line in (config_dir() / f"{entry}.yaml").read_text().splitlines() if line.strip()]
    for group in groups:
        lines += ["", f"{group}=<option>: {', '.join(group_options(group))}, or a YAML file"]
    return "\n".join(lines)


def group_options(group: str) -> list[str]:
    """The options of a config group; for rewards also every registered plugin (and module:Class)."""
    from erl_sb3.utils.config_files import config_options

    options = config_options(group)
    if group == "reward":
        from erl_sb3.rewards import available_rewards

        options = sorted({*options, *available_rewards()}) + ["package.module:Class"]
    return options
