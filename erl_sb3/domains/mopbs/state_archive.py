"""Go-Explore's archive of MOP-BS states (``merl.rl_restart_from=states``), on the cells of the
MAP-Elites archive (:class:`~erl_sb3.ea.archive.EliteArchive`)."""

from __future__ import annotations

import torch

from erl_sb3.domains.mopbs.core import MOPBSState
from erl_sb3.ea.archive import EliteArchive, cells


class StateArchive(EliteArchive):
    """Go-Explore's archive of states, on the same cells: for each (done tasks, agents alive), the
    earliest episode state seen there with steps left and a robot alive, kept as a flat vector
    (positions, alive flags, done tasks, task positions, time)."""

    option = "merl.rl_restart_from=states"

    def __init__(self, n_tasks: int, n_agents: int) -> None:
        self.n_tasks, self.n_agents = n_tasks, n_agents
        super().__init__(3 * n_agents + 3 * n_tasks + 1, n_tasks, n_agents)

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
