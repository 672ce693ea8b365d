"""``erl-sb3 <command> [key=value ...]`` (or ``python -m erl_sb3 <command>``): one entry point for
every command; ``python -m erl_sb3.<command>`` runs the same one.

Commands: train, evaluate, tune, experiment, report, bench, rewards, convert.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

#: command -> the module whose ``main(argv)`` runs it.
COMMANDS = {
    "train": "erl_sb3.train",
    "evaluate": "erl_sb3.evaluate",
    "tune": "erl_sb3.tune",
    "experiment": "erl_sb3.experiment",
    "report": "erl_sb3.report",
    "bench": "erl_sb3.bench",
    "rewards": "erl_sb3.rewards.__main__",
    "convert": "erl_sb3.convert",
}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.rstrip("\n"))
        return 0 if argv else 2
    command, *rest = argv
    if command not in COMMANDS:
        print(f"error: unknown command {command!r}: choose from {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    return importlib.import_module(COMMANDS[command]).main(rest)


if __name__ == "__main__":
    sys.exit(main())
