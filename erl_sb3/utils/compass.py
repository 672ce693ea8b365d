"""The 8 compass moves: MOP-BS's actions, and the directions a heading head projects onto."""

from __future__ import annotations

import math

import torch

N_MOVES = 8


def action_directions() -> torch.Tensor:
    """(8, 2) float64 unit vectors: action k moves along (cos k*pi/4, sin k*pi/4) (E, NE, N, ... SE)."""
    angles = torch.arange(N_MOVES, dtype=torch.float64) * (math.pi / 4)
    return torch.stack([angles.cos(), angles.sin()], -1)
