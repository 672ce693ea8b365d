"""MERL's own settings (config group ``merl``): how the learner joins the EA, and the critic-guided
variation. The EA's settings (:class:`~erl_sb3.ea.EAConfig`, group ``ea``) know nothing of them."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from erl_sb3.dqn.td import valid_compile


@dataclasses.dataclass(frozen=True)
class MERLConfig:
    """Settings of MERL's learner and variation (config group ``merl``)."""

    rl_every: int = 1  # every n-th generation the learner trains and its copy migrates (0: never)
    rl_slot: str = "child"  # child: the migrant takes a child's slot; worst: it replaces the worst member
    rl_learner: str = "clone"  # a name in erl_sb3.merl.LEARNERS or module:Class
    rl_explore: int = 0  # the learner's own epsilon-greedy rollouts per generation (data only)
    rl_explore_epsilon: float = 0.2
    rl_restarts: int = 0  # Go-Explore: the learner's rollouts a generation from mid-plan states
    rl_restart_from: str = "best"  # where the restarts start: best (the best policy's rollout), archive (an archive elite's) or states (Go-Explore's archive of states)
    variation: str = "ssne"  # a name in erl_sb3.merl.VARIATIONS or module:Class
    variation_share: float = 0.5  # of the children, rewritten by the critic-guided variation
    distill_steps: int = 50  # margin-loss distillation (critic-guided variation, rl_learner=distill)
    distill_lr: float = 0.01
    distill_margin: float = 0.05
    distill_batch: int = 256
    distill_compile: bool | str = "auto"  # through torch.compile: True, False or auto (as dqn.compile)
    portfolio_gammas: tuple[float, ...] = (
        0.9,
        0.99,
        0.999,
    )  # rl_learner=portfolio: the TD critics' discounts
    portfolio_mc: bool = True  # and a critic of Monte-Carlo returns (the rest of each complete episode)
    portfolio_ucb: float = 1.0  # UCB1's exploration weight on the migrants' G (in units of G)

    def __post_init__(self) -> None:
        def bad(key: str, valid: str) -> None:
            raise ValueError(f"merl.{key}={getattr(self, key)!r} is invalid: {valid}")

        gammas = self.portfolio_gammas
        if not isinstance(gammas, list | tuple) or not all(
            isinstance(g, int | float) and 0 < g <= 1 for g in gammas
        ):
            bad("portfolio_gammas", "must be a list of discounts in (0, 1]")
        object.__setattr__(self, "portfolio_gammas", tuple(float(g) for g in gammas))  # a YAML list
        if not gammas and not self.portfolio_mc:
            bad("portfolio_gammas", "must name a discount where portfolio_mc is false (no critic left)")
        if not self.portfolio_ucb >= 0:
            bad("portfolio_ucb", "must be >= 0 (0: always the best mean)")
        if self.rl_every < 0:
            bad("rl_every", "must be >= 0 (0 never migrates)")
        if self.rl_slot not in ("child", "worst"):
            bad(
                "rl_slot",
                "must be 'child' (the migrant takes a child's slot) or 'worst' (it replaces the worst)",
            )
        if self.rl_explore < 0:
            bad("rl_explore", "must be >= 0 (the learner's exploration rollouts per generation)")
        if self.rl_restart_from not in ("best", "archive", "states"):
            bad(
                "rl_restart_from",
                "must be 'best' (the best policy's rollout), 'archive' (an elite drawn over the archive's "
                "cells) or 'states' (states drawn over the cells of an archive of states)",
            )
        if self.rl_restarts < 0:
            bad("rl_restarts", "must be >= 0 (the learner's rollouts from mid-plan states per generation)")
        # MERL resolves the two plugin names (and train.validate checks them before a run writes anything).
        for key in ("rl_learner", "variation"):
            if not isinstance(getattr(self, key), str):
                bad(key, "must be a name, or 'package.module:Class'")
        for key in ("distill_steps", "distill_batch"):
            if getattr(self, key) < 1:
                bad(key, "must be >= 1")
        if not valid_compile(self.distill_compile):
            bad("distill_compile", "must be true, false or auto")
        for key in ("distill_lr", "distill_margin"):
            if not getattr(self, key) > 0:
                bad(key, "must be > 0")
        for key in ("rl_explore_epsilon", "variation_share"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                bad(key, "must be a probability in [0, 1]")


def moved_to_merl(
    ea: Mapping[str, Any], merl: Mapping[str, Any] | None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ``ea`` and ``merl`` sections of a saved run config or checkpoint, with the MERL keys that
    runs made before ``merl`` was its own group kept under ``ea`` moved where they are now."""
    ea, merl = dict(ea), dict(merl or {})
    merl.update({f.name: ea.pop(f.name) for f in dataclasses.fields(MERLConfig) if f.name in ea})
    return ea, merl
