"""The available rewards and their parameters: ``python -m erl_sb3.rewards`` (or ``erl-sb3 rewards``).

For each registered reward: its name, where it comes from, what it pays, and each parameter's
default, valid bounds and tuning range. ``python -m erl_sb3.rewards l1`` shows only the named ones.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from erl_sb3.rewards.base import RewardFunction
from erl_sb3.rewards.registry import available_rewards, entry_point_of, load_reward_class

from erl_sb3.utils.cli import run_cli


def describe(name: str) -> str:
    """One reward's entry: name, source, first docstring line, parameters."""
    cls = load_reward_class(name)
    ep = entry_point_of(name)
    source = f"{ep.value} ({ep.dist.name if ep.dist else 'unknown distribution'})" if ep else name
    summary = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
    overridden = cls.team_reward is not RewardFunction.team_reward
    scalar = cls.team_reward.__doc__.split("\n")[0].rstrip(".") if overridden else "the sum over agents"
    lines = [
        f"{name}: {summary}",
        f"    from {source}; the env's scalar reward: {scalar}{'' if cls.dense else '; no dense signal'}",
    ]
    for key, p in cls.params.items():
        tune = f", tuned in [{p.tune[0]}, {p.tune[1]}]{' (log)' if p.log else ''}" if p.tune else ""
        lines.append(
            f"    {key} = {p.default!r} ({p.type.__name__} in [{p.low}, {p.high}]{tune}){' ' + p.doc if p.doc else ''}"
        )
    return "\n".join(lines)


def _parse(argv: list[str]) -> list[str]:
    for name in argv:
        load_reward_class(name)  # an unknown name fails with the available ones
    return argv or available_rewards()


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, lambda names: print("\n".join(describe(n) for n in names)))


if __name__ == "__main__":
    sys.exit(main())
