"""A VMAS episode's picture with matplotlib (VMAS's own renderer needs a display): each agent's
path, shaded from its start, and the landmarks (goals, packages) where they ended."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure

from erl_sb3.domains.mopbs.render import AGENT_COLOURS
from erl_sb3.utils.io import atomic_save_figure


def draw_episode(history: list[Any], row: int = 0, title: str = "") -> Figure:
    """The figure of episode ``row`` of a rollout's states (:class:`~erl_sb3.domains.vmas.VMASState`)."""
    positions = torch.stack([s.pos[row] for s in history]).cpu().numpy()  # (T + 1, N, 2)
    landmarks = history[-1].landmarks[row].cpu().numpy()
    returns = history[-1].returns[row].cpu().numpy()
    steps = (
        int(history[-1].t)
        if history[-1].alive[row].any()
        else next(t for t, s in enumerate(history) if not bool(s.alive[row].any()))
    )
    fig = Figure(figsize=(6.4, 6.4), dpi=100)
    ax = fig.add_subplot()
    for n in range(positions.shape[1]):
        colour = AGENT_COLOURS[n % len(AGENT_COLOURS)]
        path = positions[: steps + 1, n]
        shade = np.linspace(0.25, 1.0, len(path))[:, None]
        ax.plot(path[:, 0], path[:, 1], color=colour, lw=0.6, alpha=0.4)
        ax.scatter(path[:, 0], path[:, 1], c=1 - shade * (1 - np.array(to_rgb(colour))), s=8, zorder=3,
                   label=f"agent {n} (return {returns[n]:.2f})")  # fmt: skip
    if len(landmarks):
        ax.scatter(
            landmarks[:, 0], landmarks[:, 1], marker="*", s=120, color="red", zorder=4, label="landmarks"
        )
    ax.set_title(f"{title}: mean return {returns.mean():.2f} over {steps} steps")
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=7, markerscale=0.8)
    fig.tight_layout()
    return fig


def save_episode(path: str | Path, history: list[Any], row: int = 0, title: str = "") -> Path:
    """Draw with :func:`draw_episode` and write a PNG atomically."""
    return atomic_save_figure(draw_episode(history, row, title), path)
