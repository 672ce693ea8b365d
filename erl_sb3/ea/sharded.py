"""Population evaluation sharded over Ray actors (``ea.evaluator=ray``), the way EvoTorch's
``num_actors`` shards a problem: each actor keeps its own simulator and network shape, and per
evaluation only parameter vectors go out and scores (and collected transitions) come back. The
population goes out in chunks of about :data:`CHUNK_EPISODES` episodes, handed to the actors as they
free up (``ray.util.ActorPool``), so that an actor slowed by a shared core takes fewer.

The episodes are drawn here from the run's generator (:meth:`Domain.draw`) and sent with the
shards, and greedy
rollouts of a row do not depend on the other rows, so the scores equal the local evaluator's,
seed for seed. A rollout with random actions (``epsilon > 0``) draws from the run's generator step
by step for the whole batch, and a kept history is one batch's: both run locally, unchanged.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from torch import nn

from erl_sb3.domains import Domain, make_domain
from erl_sb3.ea.evaluation import Evaluation, PopulationEvaluator, Transitions
from erl_sb3.rewards.base import RewardFunction
from erl_sb3.utils.memory import retain_freed_memory
from erl_sb3.utils.ray_cluster import connect

#: Episodes in one chunk of a sharded evaluation: 5000 balanced two actors on 10^5 members (2.0x
#: local against 1.6x for one half each; ``python -m erl_sb3.bench ray``).
CHUNK_EPISODES = 5000


class Shard:
    """A Ray actor's side: its own simulator and evaluator; one CPU thread."""

    def __init__(self, domain: dict[str, Any], q_net: nn.Module, reward: RewardFunction | None) -> None:
        torch.set_num_threads(1)
        retain_freed_memory()
        self.evaluator = PopulationEvaluator(make_domain(domain), q_net, reward)

    def evaluate(self, pop: np.ndarray, episodes: int, start: Any, collect: bool) -> dict[str, Any]:
        """The evaluation of these rows (NumPy: Ray hands arrays over without pickling them), with
        where each transition came from (step, row)."""
        ev = self.evaluator.evaluate(
            torch.from_numpy(pop.copy()),
            episodes,
            torch.Generator(),
            collect=collect,
            keep_history=collect,
            start=start,
        )
        out = ev._replace(history=None)._asdict()
        if collect:
            out["origin"] = self.evaluator.live_steps(ev.history)[1].nonzero()  # (step, row) of each
        return out


class RayEvaluator(PopulationEvaluator):
    """A :class:`PopulationEvaluator` whose greedy evaluations run as ``actors`` shards of the
    population on Ray (connected by :func:`erl_sb3.utils.ray_cluster.connect`)."""

    def __init__(
        self, sim: Domain, q_net: nn.Module, reward: RewardFunction | None = None, actors: int = 2
    ) -> None:
        super().__init__(sim, q_net, reward)
        ray = connect("ea.evaluator=ray")
        remote = ray.remote(num_cpus=1)(Shard)
        net = copy.deepcopy(q_net).cpu()
        self.shards = [remote.remote(sim.spec(), net, reward) for _ in range(actors)]
        self._ray = ray

    def close(self) -> None:
        """Release the actors (they also go when this evaluator does)."""
        for shard in self.shards:
            self._ray.kill(shard)
        self.shards = []

    def evaluate(
        self,
        pop: torch.Tensor,
        episodes: int,
        generator: torch.Generator,
        epsilon: float | torch.Tensor = 0.0,
        collect: bool = False,
        keep_history: bool = False,
        start: Any = None,
    ) -> Evaluation:
        explores = bool((torch.as_tensor(epsilon) > 0).any())
        per_row = start is not None and isinstance(start.t, torch.Tensor)
        if explores or keep_history or per_row or len(pop) < len(self.shards):
            return super().evaluate(pop, episodes, generator, epsilon, collect, keep_history, start)
        self._check_collect(collect)
        start = self.draw(episodes, generator) if start is None else start
        actors = len(self.shards)
        chunks = actors * -(-len(pop) * episodes // (actors * CHUNK_EPISODES))  # a multiple of actors
        rows = np.array_split(pop.detach().cpu().numpy(), min(chunks, len(pop)))
        sent = self._ray.put(type(start)(*(x.cpu() if isinstance(x, torch.Tensor) else x for x in start)))
        pool = self._ray.util.ActorPool(self.shards)
        parts = list(pool.map(lambda shard, r: shard.evaluate.remote(r, episodes, sent, collect), rows))
        return _joined(parts, [len(r) * episodes for r in rows])


def _joined(parts: list[dict[str, Any]], batch_rows: list[int]) -> Evaluation:
    """One Evaluation from the shards', rows in order; transitions in the local evaluator's order
    (step-major, then batch row)."""
    cat = {key: torch.cat([p[key] for p in parts]) for key in ("scores", "episode_scores")}
    finals = [p["final"] for p in parts]
    final = type(finals[0])(*(torch.cat(fields) for fields in zip(*(f[:-1] for f in finals), strict=True)),
                            max(int(f.t) for f in finals))  # fmt: skip
    transitions = None
    if parts[0]["transitions"] is not None:
        offsets = torch.tensor([0, *batch_rows]).cumsum(0)[:-1].tolist()
        keys = torch.cat(
            [
                p["origin"][:, 0] * sum(batch_rows) + p["origin"][:, 1] + o
                for p, o in zip(parts, offsets, strict=True)
            ]
        )
        order = keys.argsort(stable=True)
        transitions = Transitions(
            *(torch.cat(x)[order] for x in zip(*(p["transitions"] for p in parts), strict=True))
        )
    return Evaluation(**cat, names=parts[0]["names"], env_steps=sum(p["env_steps"] for p in parts),
                      batch_steps=max(p["batch_steps"] for p in parts), transitions=transitions, final=final,
                      history=None)  # fmt: skip


def make_evaluator(
    ea: Any, sim: Domain, q_net: nn.Module, reward: RewardFunction | None
) -> PopulationEvaluator:
    """The evaluator ``ea.evaluator`` names: local, or sharded over ``ea.actors`` Ray actors."""
    if ea.evaluator == "ray":
        return RayEvaluator(sim, q_net, reward, ea.actors)
    return PopulationEvaluator(sim, q_net, reward)
