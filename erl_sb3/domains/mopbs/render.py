"""Trajectory pictures in the style of the paper's Figs. 4-8."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from erl_sb3.domains.mopbs.core import MOPBSState
from erl_sb3.domains.mopbs.scenario import Scenario

AGENT_COLOURS = [
    "tab:green",
    "tab:orange",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
    "tab:gray",
]


def trajectory_arrays(history: Sequence[MOPBSState], row: int = 0) -> dict[str, np.ndarray]:
    """Episode ``row`` of a batch's states from reset on, as :func:`draw_trajectory`'s arrays."""
    return {
        "positions": torch.stack([s.pos[row] for s in history]).cpu().numpy(),
        "alive": torch.stack([s.alive[row] for s in history]).cpu().numpy(),
        "tasks": history[-1].tasks[row].cpu().numpy(),
        "done_tasks": history[-1].done_tasks[row].cpu().numpy(),
    }


def _draw_agent(ax: Axes, n: int, positions: np.ndarray, alive: np.ndarray) -> None:
    """Agent ``n``'s path, ``positions`` (T+1, 2), shaded from light (start) to its colour: the
    points while alive, plus the point where it was lost (it stays there), marked with an x."""
    steps = len(positions)
    last = min(int(alive.sum()) if not alive.all() else steps - 1, steps - 1)
    path = positions[: last + 1]
    colour = AGENT_COLOURS[n % len(AGENT_COLOURS)]
    shade = np.linspace(0.25, 1.0, len(path))[:, None]
    ax.plot(path[:, 0], path[:, 1], color=colour, lw=0.6, alpha=0.4)
    ax.scatter(path[:, 0], path[:, 1], c=1 - shade * (1 - np.array(to_rgb(colour))), s=10, zorder=3)
    ax.scatter([], [], color=colour, s=10, label=f"agent {n}")
    if not alive[-1]:
        ax.scatter(*path[-1], marker="x", s=90, color="black", zorder=4)


def draw_trajectory(
    scenario: Scenario,
    positions: np.ndarray,
    alive: np.ndarray,
    tasks: np.ndarray,
    done_tasks: np.ndarray,
    title: str | None = None,
    figure: Figure | None = None,
) -> Figure:
    """Draw one episode: ``positions`` (T+1, N, 2) and ``alive`` (T+1, N) from the reset state on,
    ``tasks`` (K, 2) and the final ``done_tasks`` (K,). Returns the matplotlib figure: ``figure``
    redrawn (a window's), or a new one outside pyplot, so no backend or global state is touched."""
    positions, alive = np.asarray(positions), np.asarray(alive, dtype=bool)
    tasks, done_tasks = np.asarray(tasks), np.asarray(done_tasks, dtype=bool)
    fig = figure if figure is not None else Figure(figsize=(6.4, 6.4), dpi=100)
    fig.clear()
    ax = fig.add_subplot()
    base = np.asarray(scenario.base)
    ax.add_patch(Circle(base, scenario.comm_range, color="tab:blue", fill=False, ls="--", lw=1, alpha=0.6))
    for n in range(positions.shape[1]):
        _draw_agent(ax, n, positions[:, n], alive[:, n])
    for (x, y), done in zip(tasks, done_tasks, strict=True):
        if done:
            ax.scatter(x, y, s=140, facecolor="none", edgecolor="red", lw=2, zorder=2)
            ax.scatter(x, y, s=40, marker="*", color="red", zorder=5)
        else:
            ax.scatter(x, y, s=60, color="red", zorder=2)
        ax.add_patch(Circle((x, y), scenario.task_radius, color="red", alpha=0.15))
    ax.scatter(*base, s=120, color="tab:blue", zorder=5, label="base")
    g = int(done_tasks.sum() + alive[-1].sum())
    ax.set_title(
        title or f"G = {g}  ({int(done_tasks.sum())} tasks, {int(alive[-1].sum())} agents connected)"
    )
    ax.set_aspect("equal")
    span = max(
        np.abs(np.concatenate([tasks - base, positions.reshape(-1, 2) - base])).max(), scenario.comm_range
    )
    ax.set_xlim(base[0] - 1.1 * span, base[0] + 1.1 * span)
    ax.set_ylim(base[1] - 1.1 * span, base[1] + 1.1 * span)
    ax.legend(loc="lower left", fontsize=7, markerscale=0.8)
    ax.text(0.99, 0.01, "x = agent lost, ★ = task done", transform=ax.transAxes, ha="right", fontsize=7)
    fig.tight_layout()
    return fig


def figure_to_rgb(fig: Figure) -> np.ndarray:
    """The figure as an (H, W, 3) uint8 array."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_trajectory(path: str | Path, *args, **kwargs) -> Path:
    """Draw with :func:`draw_trajectory` and write a PNG atomically (temp file, then rename)."""
    from erl_sb3.utils.io import atomic_save_figure

    return atomic_save_figure(draw_trajectory(*args, **kwargs), path)
