"""A MAP-Elites archive of stepping stones: the fittest member seen in each cell of a grid of a
domain's behaviour measures, on pyribs' ``GridArchive`` (MOP-BS's cells: which tasks were done,
how many agents stayed alive; :mod:`erl_sb3.domains.mopbs.state_archive`).

Selection keeps only the fittest; a member that completed tasks 2 and 5 but lost two robots is
discarded as soon as a safer member scores more. The archive keeps it in its own cell, and
``ea.archive_share`` of the children take their second parent from it (uniformly over the cells,
as MAP-Elites selects), so partial plans survive to be combined (with ``ea.crossover=heads``, whole
agents' policies from each).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from erl_sb3.utils.imports import moved


class EliteArchive:
    """The best member (by selection fitness) per cell of a grid of integer measures, ``dims[i]``
    cells along measure i (a domain's :meth:`~erl_sb3.domains.base.Domain.archive_dims`), over
    vectors of ``solution_dim``. A cell's measures are given at its bin centre (integer + 0.5)."""

    option = "ea.archive_share > 0"  #: the setting that makes one, for messages

    def __init__(self, solution_dim: int, dims: Sequence[int]) -> None:
        try:
            from ribs.archives import GridArchive
        except ImportError as e:
            raise ImportError(f"{self.option} needs pyribs: pip install 'erl-sb3[qd]'") from e
        self.grid = GridArchive(
            solution_dim=solution_dim, dims=list(dims), ranges=[(0, d) for d in dims],
            solution_dtype=np.float32, objective_dtype=np.float64, measures_dtype=np.float64,
        )  # fmt: skip

    def __len__(self) -> int:
        return len(self.grid)

    def add(self, vectors: torch.Tensor, fitness: torch.Tensor, measures: np.ndarray) -> None:
        """Offer ``vectors`` (k, D) with their selection ``fitness`` (k,) at their cells."""
        self.grid.add(vectors.detach().cpu().float().numpy(), fitness.double().numpy(), measures)

    def sample(self, n: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` elites drawn uniformly over the occupied cells with ``generator`` (so a run is
        reproducible and resumes exactly): their vectors (n, D) and fitness (n,)."""
        cells = np.sort(self.grid.data("index"))
        chosen = cells[torch.randint(len(cells), (n,), generator=generator).numpy()]
        _, data = self.grid.retrieve(np.asarray(self.grid.int_to_grid_index(chosen), np.float64) + 0.5)
        return torch.from_numpy(data["solution"]), torch.from_numpy(data["objective"]).float()

    def state_dict(self) -> dict[str, Any]:
        """The archive as tensors, in cell order."""
        data = self.grid.data()
        order = np.argsort(data["index"])
        return {key: torch.from_numpy(np.ascontiguousarray(data[key][order]))
                for key in ("solution", "objective", "measures")}  # fmt: skip

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Put back what :meth:`state_dict` gave (one elite per cell, so adding them rebuilds it)."""
        self.grid.clear()
        if len(state["objective"]):
            self.grid.add(state["solution"].numpy(), state["objective"].numpy(), state["measures"].numpy())


def __getattr__(name: str) -> Any:
    """MOP-BS's ``StateArchive``, its cells and their task limit moved to
    :mod:`erl_sb3.domains.mopbs.state_archive`."""
    if name in ("StateArchive", "cells", "MAX_TASKS"):
        return moved(__name__, "erl_sb3.domains.mopbs.state_archive", name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
