"""A MAP-Elites archive of stepping stones: the fittest member seen in each cell of (which tasks
were done, how many agents stayed alive), on pyribs' ``GridArchive``.

Selection keeps only the fittest; a member that completed tasks 2 and 5 but lost two robots is
discarded as soon as a safer member scores more. The archive keeps it in its own cell, and
``ea.archive_share`` of the children take their second parent from it (uniformly over the cells,
as MAP-Elites selects), so partial plans survive to be combined (with ``ea.crossover=heads``, whole
agents' policies from each).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from erl_sb3.utils.imports import moved

#: The most tasks the done-task bitmask covers (2^16 cells per agent count).
MAX_TASKS = 16


class EliteArchive:
    """The best member (by selection fitness) per (done-task bitmask, agents alive) cell of a
    scenario with ``n_tasks`` tasks and ``n_agents`` agents, over vectors of ``solution_dim``."""

    option = "ea.archive_share > 0"  #: the setting that makes one, for messages

    def __init__(self, solution_dim: int, n_tasks: int, n_agents: int) -> None:
        try:
            from ribs.archives import GridArchive
        except ImportError as e:
            raise ImportError(f"{self.option} needs pyribs: pip install 'erl-sb3[qd]'") from e
        if n_tasks > MAX_TASKS:
            raise ValueError(
                f"{self.option} needs at most {MAX_TASKS} tasks (a cell per done-task subset), got {n_tasks}"
            )
        self.grid = GridArchive(
            solution_dim=solution_dim, dims=[2**n_tasks, n_agents + 1], ranges=[(0, 2**n_tasks), (0, n_agents + 1)],
            solution_dtype=np.float32, objective_dtype=np.float64, measures_dtype=np.float64,
        )  # fmt: skip

    def __len__(self) -> int:
        return len(self.grid)

    @staticmethod
    def measures(final: Any, k: int, episodes: int) -> np.ndarray:
        """(k, 2) each policy's cell, from the final state of its first episode (rows are
        policy-major): the done tasks as a bitmask and the agents alive, at bin centres."""
        first = slice(None, k * episodes, episodes)
        return cells(final.done_tasks[first], final.alive[first])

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


def cells(done_tasks: torch.Tensor, alive: torch.Tensor) -> np.ndarray:
    """(R, 2) the cells of R episode states, (R, K) done tasks and (R, N) alive flags: the done
    tasks as a bitmask and the agents alive, at bin centres."""
    done = done_tasks.cpu().long()
    bits = (done << torch.arange(done.shape[1])).sum(1)
    return torch.stack([bits, alive.cpu().sum(1)], 1).double().numpy() + 0.5


def __getattr__(name: str) -> Any:
    """``StateArchive`` moved to :mod:`erl_sb3.domains.mopbs.state_archive` (MOP-BS's own)."""
    if name == "StateArchive":
        return moved(__name__, "erl_sb3.domains.mopbs.state_archive", name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
