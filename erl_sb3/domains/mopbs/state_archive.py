"""MOP-BS's archives: the MAP-Elites archive's cells (which tasks were done, how many agents stayed
alive; :class:`~erl_sb3.ea.archive.EliteArchive`), and Go-Explore's archive of states on the same
cells (``merl.rl_restart_from=states``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from erl_sb3.domains.mopbs.core import MOPBSState
from erl_sb3.ea.archive import EliteArchive

#: The most tasks the done-task bitmask covers (2^16 cells per agent count).
MAX_TASKS = 16


def archive_dims(n_tasks: int, n_agents: int) -> tuple[int, int]:
    """The grid of the cells: every done-task subset, times 0 to ``n_agents`` agents alive."""
    if n_tasks > MAX_TASKS:
        raise ValueError(
            f"{EliteArchive.option} needs at most {MAX_TASKS} tasks (a cell per done-task subset), got {n_tasks}"
        )
    return 2**n_tasks, n_agents + 1


def cells(done_tasks: torch.Tensor, alive: torch.Tensor) -> np.ndarray:
    """(R, 2) the cells of R episode states, (R, K) done tasks and (R, N) alive flags: the done
    tasks as a bitmask and the agents alive, at bin centres."""
    done = done_tasks.cpu().long()
    bits = (done << torch.arange(done.shape[1])).sum(1)
    return torch.stack([bits, alive.cpu().sum(1)], 1).double().numpy() + 0.5


def measures(final: Any, k: int, episodes: int) -> np.ndarray:
    """(k, 2) each policy's cell, from the final state of its first episode (rows are
    policy-major)."""
    first = slice(None, k * episodes, episodes)
    return cells(final.done_tasks[first], final.alive[first])


class StateArchive(EliteArchive):
    """Go-Explore's archive of states, on the same cells: for each (done tasks, agents alive), the
    earliest episode state seen there with steps left and a robot alive, kept as a flat vector
    (positions, alive flags, done tasks, task positions, time)."""

    option = "merl.rl_restart_from=states"

    def __init__(self, n_tasks: int, n_agents: int) -> None:
        self.n_tasks, self.n_agents = n_tasks, n_agents
        super().__init__(3 * n_agents + 3 * n_tasks + 1, archive_dims(n_tasks, n_agents))

    def add_states(self, history: list[MOPBSState], horizon: int) -> None:
        """Offer every episode state of a rollout's ``history`` (earlier is better)."""
        pos, alive, done, tasks = (torch.stack([getattr(h, f) for h in history]).flatten(0, 1)
                                   for f in ("pos", "alive", "done_tasks", "tasks"))  # fmt: skip
        b = history[0].batch_size
        t = torch.stack([torch.as_tensor(h.t, device=pos.device).expand(b) for h in history]).flatten()
        keep = alive.any(-1) & (t < horizon - 1)
        if not bool(keep.any()):
            return
        vectors = torch.cat(
            [pos.flatten(1), alive.float(), done.float(), tasks.flatten(1), t[:, None].float()], 1
        )
        self.add(vectors[keep], -t[keep].double(), cells(done[keep], alive[keep]))

    def draw(self, n: int, generator: torch.Generator) -> MOPBSState:
        """``n`` archived states drawn uniformly over the occupied cells, as one batch of episodes
        at their own times ((n,) t)."""
        vectors, _ = self.sample(n, generator)
        n_agents, n_tasks = self.n_agents, self.n_tasks
        pos, alive, done, tasks, t = vectors.split([2 * n_agents, n_agents, n_tasks, 2 * n_tasks, 1], 1)
        return MOPBSState(pos.reshape(n, n_agents, 2), alive.bool(), done.bool(), tasks.reshape(n, n_tasks, 2),
                          t.squeeze(1).long())  # fmt: skip
