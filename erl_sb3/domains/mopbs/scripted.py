"""Hand-written reference policies: the scripted relay-chain plan and a uniform random policy.

They set the scale of the results: random scores G ~ 4 on the paper scenario, the
relay chains score the full 8.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from erl_sb3.domains.mopbs.core import MOPBSSimulator, MOPBSState, nearest_open_task
from erl_sb3.domains.mopbs.scenario import Scenario


def greedy_actions(sim: MOPBSSimulator, pos: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """(B, N) the action whose move brings each agent closest to its target (B, N, 2): of the 8
    moves, or with headings (``actions: heading``) the straight line's angle, so that every
    hand-written plan plays either action space."""
    if sim.continuous:
        to = targets - pos
        return torch.atan2(to[..., 1], to[..., 0])
    after = pos.unsqueeze(-2) + sim.moves  # (B, N, 8, 2)
    return (after - targets.unsqueeze(-2)).square().sum(-1).argmin(-1)


class RelayChainPolicy:
    """Pairs of agents form two-hop chains: a relay holds a point between two neighbouring tasks
    at ``relay_radius`` from the base, the tip visits its pair's tasks in turn.

    Works for an even number of agents with the tasks sorted by bearing and split evenly between
    the pairs (the paper scenario: two pairs, two tasks each).
    """

    def __init__(self, sim: MOPBSSimulator, relay_radius: float = 15000.0) -> None:
        if sim.n_agents % 2 or sim.n_tasks % (sim.n_agents // 2):
            raise ValueError(
                f"RelayChainPolicy needs an even n_agents dividing the tasks into pairs' shares, "
                f"got n_agents={sim.n_agents}, n_tasks={sim.n_tasks}"
            )
        self.sim = sim
        self.relay_radius = relay_radius

    def __call__(self, state: MOPBSState) -> torch.Tensor:
        sim, b = self.sim, state.batch_size
        pairs = sim.n_agents // 2
        rel = state.tasks - sim.base
        order = torch.atan2(rel[..., 1], rel[..., 0]).argsort(-1, descending=True)  # (B, K)
        share = order.view(b, pairs, -1)  # task indices of each pair, by bearing
        share_pos = torch.gather(state.tasks, 1, share.flatten(1).unsqueeze(-1).expand(-1, -1, 2)).view(
            b, pairs, -1, 2
        )
        share_done = torch.gather(state.done_tasks, 1, share.flatten(1)).view(b, pairs, -1)
        # Tip target: the first open task of its share (the last one once all are done).
        first_open = torch.where(share_done.all(-1), share_done.shape[-1] - 1, (~share_done).int().argmax(-1))
        tip_target = torch.gather(share_pos, 2, first_open[..., None, None].expand(-1, -1, 1, 2)).squeeze(2)
        mid = share_pos.mean(2) - sim.base
        relay_target = sim.base + self.relay_radius * mid / mid.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        targets = torch.stack([tip_target, relay_target], 2).view(b, sim.n_agents, 2)
        return greedy_actions(sim, state.pos, targets)


def chain_depth(distance: float, sim: MOPBSSimulator) -> int:
    """The robots a chain to a point ``distance`` from the base needs: ⌈distance / hop⌉, with hops
    ``comm_range - 3 * speed`` long, the margin that a tip overshooting its target by one step and
    relays oscillating one step about theirs take up."""
    return max(1, math.ceil(distance / (sim.scenario.comm_range - 3 * sim.scenario.speed)))


def chain_plan(tasks: torch.Tensor, sim: MOPBSSimulator) -> tuple[list[int], list[list[int]]]:
    """One episode's chains for the K tasks (K, 2): each chain's robots and its tip's route (task
    indices). Tasks no chain of all N robots reaches are left out. Of the rest, sorted by bearing,
    the most chains that N robots can build take contiguous shares, each chain as deep as its
    farthest task needs; a tip visits its share in bearing order, and the robots left over stay
    at the base."""
    rel = (tasks - sim.base).double()
    far = rel.norm(dim=-1).tolist()
    bearing = torch.atan2(rel[:, 1], rel[:, 0]).tolist()
    reachable = sorted((i for i in range(len(far)) if chain_depth(far[i], sim) <= sim.n_agents),
                       key=lambda i: -bearing[i])  # fmt: skip
    for chains in range(min(len(reachable), sim.n_agents), 0, -1):
        shares = [
            reachable[len(reachable) * c // chains : len(reachable) * (c + 1) // chains]
            for c in range(chains)
        ]
        depths = [chain_depth(max(far[i] for i in share), sim) for share in shares]
        if sum(depths) <= sim.n_agents:
            return depths, shares
    return [], []


class ChainPolicy:
    """Relay chains for any N and any layout (:func:`chain_plan`): each chain's relays hold evenly
    spaced points on the line from the base to their tip, wherever the tip is, so that no hop is
    longer than ``comm_range``; the tip visits its share of the tasks, then stays at the last."""

    def __init__(self, sim: MOPBSSimulator) -> None:
        s = sim.scenario
        if s.comm_range <= 3 * s.speed:
            raise ValueError(
                f"ChainPolicy needs comm_range > 3 * speed for its hops' margin, got comm_range={s.comm_range}, "
                f"speed={s.speed}"
            )
        self.sim = sim
        self._tasks: torch.Tensor | None = None

    def _plan(self, tasks: torch.Tensor) -> None:
        """Per episode: each robot's tip (B, N), its place along the tip's line (B, N; 0 for a robot
        at the base, 1 for a tip), each robot's route (B, N, J, task indices, the last repeated)."""
        b, n = tasks.shape[0], self.sim.n_agents
        tip = torch.zeros(b, n, dtype=torch.long)
        place = torch.zeros(b, n, dtype=self.sim.dtype)
        routes = [[[0] for _ in range(n)] for _ in range(b)]
        for e in range(b):
            depths, shares = chain_plan(tasks[e], self.sim)
            start = 0
            for depth, share in zip(depths, shares, strict=True):
                robots = range(start, start + depth)
                tip[e, robots] = start + depth - 1
                place[e, robots] = torch.arange(1, depth + 1, dtype=self.sim.dtype) / depth
                for r in robots:
                    routes[e][r] = share
                start += depth
            tip[e, start:] = torch.arange(start, n)
        longest = max(len(r) for episode in routes for r in episode)
        padded = [[r + r[-1:] * (longest - len(r)) for r in episode] for episode in routes]
        device = self.sim.device
        self._tip, self._place = tip.to(device), place.to(device)
        self._route = torch.tensor(padded, dtype=torch.long, device=device)  # (B, N, J)
        self._tasks = tasks

    def __call__(self, state: MOPBSState) -> torch.Tensor:
        if state.tasks is not self._tasks:
            self._plan(state.tasks)
        sim, route = self.sim, self._route
        b, n, j = route.shape
        done = state.done_tasks.gather(1, route.flatten(1)).view(b, n, j)
        step = torch.where(done.all(-1), j - 1, (~done).int().argmax(-1))  # first open stop, else the last
        task = route.gather(2, step.unsqueeze(-1)).squeeze(-1)  # (B, N)
        goal = state.tasks.gather(1, task.unsqueeze(-1).expand(-1, -1, 2))
        tip_pos = state.pos.gather(1, self._tip.unsqueeze(-1).expand(-1, -1, 2))
        place = self._place.unsqueeze(-1)
        is_tip = (self._tip == torch.arange(n, device=sim.device)) & (self._place == 1)
        targets = torch.where(is_tip.unsqueeze(-1), goal, sim.base + place * (tip_pos - sim.base))
        return greedy_actions(sim, state.pos, targets)


class NearestTaskChainPolicy:
    """Pairs (tip 2j, relay 2j + 1): the tip homes on its nearest incomplete task, the relay on the
    point half-way from the base to the tip's target. Needs no task order, so it plays any random
    scenario; with ``obs_nearest_task`` observed it is a linear heading policy."""

    def __init__(self, sim: MOPBSSimulator) -> None:
        if sim.n_agents % 2:
            raise ValueError(f"NearestTaskChainPolicy needs an even n_agents, got {sim.n_agents}")
        self.sim = sim

    def __call__(self, state: MOPBSState) -> torch.Tensor:
        # Once every task is done the target is the base: the pairs go home.
        _, target = nearest_open_task(state.pos, state.tasks, state.done_tasks, self.sim.base)
        tips = target[:, 0::2]
        relays = self.sim.base + 0.5 * (tips - self.sim.base)
        targets = torch.stack([tips, relays], 2).flatten(1, 2)
        return greedy_actions(self.sim, state.pos, targets)


class RandomPolicy:
    """Uniform random joint actions from a seeded generator: moves, or angles in [-pi, pi)."""

    def __init__(self, sim: MOPBSSimulator, seed: int = 0) -> None:
        self.sim = sim
        self.generator = torch.Generator().manual_seed(seed)

    def __call__(self, state: MOPBSState) -> torch.Tensor:
        return self.sim.random_actions((state.batch_size, self.sim.n_agents), self.generator).to(
            self.sim.device
        )


def run_policy(
    sim: MOPBSSimulator, policy, batch_size: int, seed: int = 0
) -> tuple[MOPBSState, list[MOPBSState]]:
    """Roll ``policy(state) -> actions`` for a whole episode; returns the final state and history."""
    history = sim.rollout(sim.reset(batch_size, seed=seed), policy)
    return history[-1], history


#: The hand-written policies by short name (``scripted:<name>`` for ``python -m erl_sb3.evaluate``).
POLICIES = {
    "random": RandomPolicy,
    "nearest": NearestTaskChainPolicy,
    "relay": RelayChainPolicy,
    "chain": ChainPolicy,
}


def make_policy(name: str, sim: MOPBSSimulator, seed: int = 0):  # noqa: ANN201 (one of three classes)
    """The policy ``name`` of :data:`POLICIES` for ``sim`` (the random walk seeded with ``seed``);
    a ValueError where it cannot play the scenario (the relay chain needs pairs sharing the tasks)."""
    if name not in POLICIES:
        raise ValueError(
            f"scripted:{name} is invalid: choose one of {', '.join(f'scripted:{n}' for n in POLICIES)}"
        )
    return RandomPolicy(sim, seed=seed) if name == "random" else POLICIES[name](sim)


def scripted_scores(
    sim: MOPBSSimulator, episodes: int, seed: int = 0, names: Sequence[str] = tuple(POLICIES)
) -> dict[str, torch.Tensor]:
    """(E,) each episode's G of the hand-written policies ``names`` (every one) that can play
    ``sim``'s scenario, on the ``episodes`` episodes that ``seed`` draws (those an evaluation
    seeded so meets)."""
    out = {}
    for name in names:
        try:
            policy = make_policy(name, sim, seed)
        except ValueError:
            continue
        final, _ = run_policy(sim, policy, episodes, seed=seed)
        out[name] = sim.global_reward(final).float().cpu()
    return out


def reference_scores(scenario: Scenario, episodes: int = 200, seed: int = 0) -> dict[str, float]:
    """The references every result stands beside: the mean G of each hand-written policy that can
    play ``scenario`` over ``episodes`` episodes, and ``hold``, the hold-position control (every
    agent kept at the base: G = n_agents, no task)."""
    means = {n: float(g.mean()) for n, g in scripted_scores(MOPBSSimulator(scenario), episodes, seed).items()}
    return {**means, "hold": float(scenario.n_agents)}


__all__ = [
    "POLICIES",
    "ChainPolicy",
    "NearestTaskChainPolicy",
    "RandomPolicy",
    "RelayChainPolicy",
    "chain_depth",
    "chain_plan",
    "greedy_actions",
    "make_policy",
    "reference_scores",
    "scripted_scores",
    "run_policy",
]
