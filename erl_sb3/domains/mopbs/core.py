"""The MOP-BS rules: a batched, device-agnostic torch simulator.

Every consumer (the Gymnasium env, the PettingZoo env, the population evaluator, the rewards)
runs this module, over a batch of B episodes that all advance in lock-step. On CPU tensors its
costly parts run in :mod:`erl_sb3.domains.mopbs.kernels`, the same rules compiled, with the same bits.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import torch

from erl_sb3.domains.base import Domain
from erl_sb3.domains.mopbs import kernels
from erl_sb3.domains.mopbs.scenario import Scenario, make_scenario
from erl_sb3.utils.compass import N_MOVES, action_directions

N_ACTIONS = N_MOVES


class MOPBSState(NamedTuple):
    """The state of B episodes. Tensors are never modified in place, so old states stay valid."""

    pos: torch.Tensor  # (B, N, 2) agent positions
    alive: torch.Tensor  # (B, N) bool, connected to the base
    done_tasks: torch.Tensor  # (B, K) bool, task completed at some step
    tasks: torch.Tensor  # (B, K, 2) task positions (fixed or drawn per episode)
    t: int | torch.Tensor  # steps taken so far: shared by the batch, or (B,) per episode (vector env)

    @property
    def batch_size(self) -> int:
        return self.pos.shape[0]


def distances(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Euclidean distances (..., P, Q) between points a (..., P, 2) and b (..., Q, 2), computed per
    pair (not by the matmul expansion), so range checks at the boundary are exact. On the CPU a
    numba kernel computes the same bits as torch's ``cdist`` (:mod:`erl_sb3.domains.mopbs.kernels`)."""
    if a.shape[-1] == 2 and kernels.runs(a, b):
        return kernels.distances(a, b)
    return torch.cdist(a, b, compute_mode="donot_use_mm_for_euclid_dist")


def nearest_open_task(
    pos: torch.Tensor, tasks: torch.Tensor, done: torch.Tensor, base: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per agent, the distance (B, N) to its nearest incomplete task (inf once all are done) and
    that task's position (B, N, 2; the ``base`` once all are done)."""
    d = distances(pos, tasks).masked_fill(done.unsqueeze(-2), torch.inf)  # (B, N, K)
    dist, index = d.min(-1)
    point = tasks.gather(1, index.unsqueeze(-1).expand(-1, -1, 2))
    return dist, torch.where(dist.isinf().unsqueeze(-1), base, point)


def nearest_other_agent(pos: torch.Tensor, alive: torch.Tensor, base: torch.Tensor) -> torch.Tensor:
    """(B, N) each agent's distance to the nearest other alive agent, or to the ``base`` (2,) where
    no other agent is alive, for ``pos`` (B, N, 2) and ``alive`` (B, N) (L1's spacing); numba's
    kernel on the CPU, the same bits."""
    if kernels.runs(pos, base):
        return kernels.nearest_other(pos, alive, base)
    # inf to dead agents by an added row: a broadcast masked_fill costs 10x more
    d = distances(pos, pos) + torch.where(alive, 0.0, torch.inf).unsqueeze(-2)
    d.diagonal(dim1=-2, dim2=-1).fill_(torch.inf)  # oneself is no other agent
    others = alive.sum(-1, keepdim=True) - alive.long() > 0  # (B, N) without an (N, N) mask
    return torch.where(others, d.amin(-1), (pos - base).norm(dim=-1))


def reachable(pos: torch.Tensor, alive: torch.Tensor, base: torch.Tensor, comm_range: float) -> torch.Tensor:
    """Which alive agents are linked to the base, directly or over any number of hops.

    ``pos`` (..., N, 2), ``alive`` (..., N) bool, ``base`` (2,); returns (..., N) bool. A flood fill
    from the base over the link graph: rounds of one batched vector-matrix product, each adding the
    agents one more hop away, until a round adds none (at most N - 1 rounds; all N - 1 under
    torch.compile). The rounds follow the batch's longest relay chain, so N agents cost O(N^2) per
    round instead of O(N^3) in all.
    """
    n = pos.shape[-2]
    alive_f = alive.to(pos.dtype)
    links = (distances(pos, pos) <= comm_range).to(pos.dtype) * alive_f.unsqueeze(-1)  # from alive agents
    reach = ((pos - base).norm(dim=-1) <= comm_range).to(pos.dtype) * alive_f  # (..., N)
    # links[i, i] = 1 for an alive agent (distance 0), so each round keeps what was reached.
    for _ in range(n - 1):
        grown = (reach.unsqueeze(-2) @ links).squeeze(-2).clamp_max_(1.0)
        # Compiled (torch.compile), every round runs: a data-dependent exit would split the graph.
        if not torch.compiler.is_compiling() and torch.equal(grown, reach):
            break
        reach = grown
    return (reach * alive_f) > 0


class MOPBSSimulator(Domain):
    """Batched MOP-BS dynamics for one scenario on one device: the ``mopbs`` domain.

    ``reset`` starts B episodes; ``step`` applies the step rules in order (move, complete tasks,
    connectivity, count time) and returns the next state; ``observe`` and ``global_reward`` read a
    state. States are values, so a rollout can go on from any of them.
    """

    name = "mopbs"
    score_names = ("G", "tasks", "alive", "reach")
    discrete_actions = "moves"
    champion_scores = ("tasks", "alive")
    compilable = True
    n_actions = N_ACTIONS
    obs_size = None  # one joint observation: no agent has its own

    #: Elements of one (steps, B, N, K) distance block in :meth:`closest_approach` (64 MiB).
    REACH_BLOCK = 2**24

    def __init__(self, scenario: Scenario | str | dict[str, Any], device: str | torch.device = "cpu") -> None:
        scenario = make_scenario(scenario)
        self.scenario = scenario
        self.device = torch.device(device)
        self.dtype = torch.float32
        s = scenario
        kw = {"device": self.device, "dtype": self.dtype}
        self.base = torch.tensor(s.base, **kw)
        self.moves = (s.speed * action_directions()).to(**kw)  # (8, 2)
        self.fixed_tasks = torch.tensor(s.tasks, **kw) if s.random_tasks is None else None
        if s.current is not None:
            self.drift = torch.tensor(s.current.velocity, **kw)
            self.drift_gradient = torch.tensor(s.current.gradient, **kw) / s.comm_range
        self.continuous = s.actions == "heading"
        self.n_agents = s.n_agents
        self.n_tasks = s.n_tasks
        self.horizon = s.horizon
        self.obs_dim = s.obs_dim

    def reset(
        self, batch_size: int, seed: int | None = None, generator: torch.Generator | None = None
    ) -> MOPBSState:
        """Start ``batch_size`` episodes with every agent at the base.

        Random task positions (when the scenario draws them) come from ``generator`` (a CPU
        generator, so the draw is the same on every device) or a fresh one seeded with ``seed``.
        """
        s = self.scenario
        if s.random_tasks is None:
            tasks = self.fixed_tasks.expand(batch_size, -1, -1).contiguous()
        else:
            if generator is None:
                generator = torch.Generator()
                generator.manual_seed(seed if seed is not None else torch.seed())
            rt = s.random_tasks
            u = torch.rand(batch_size, rt.n_tasks, 2, generator=generator, dtype=torch.float64)
            radius = rt.radius[0] + (rt.radius[1] - rt.radius[0]) * u[..., 0]
            bearing = torch.deg2rad(rt.bearing[0] + (rt.bearing[1] - rt.bearing[0]) * u[..., 1])
            if rt.sort_by_bearing:
                bearing, order = bearing.sort(-1)
                radius = radius.gather(-1, order)
            offsets = torch.stack([radius * bearing.cos(), radius * bearing.sin()], -1)
            tasks = offsets.to(self.device, self.dtype) + self.base
        pos = self.base.expand(batch_size, self.n_agents, 2).clone()
        alive = torch.ones(batch_size, self.n_agents, dtype=torch.bool, device=self.device)
        done = torch.zeros(batch_size, self.n_tasks, dtype=torch.bool, device=self.device)
        return MOPBSState(pos, alive, done, tasks, 0)

    def step(self, state: MOPBSState, actions: torch.Tensor) -> MOPBSState:
        """Advance every episode by one step; ``actions`` is (B, N): integers in [0, 8), or with
        ``actions: heading`` angles in radians, each robot moving ``speed`` along its own."""
        s = self.scenario
        # 1. Alive agents move (own action plus the ocean current); dead agents stay.
        if self.continuous:
            angle = actions.to(self.dtype)
            delta = s.speed * torch.stack([angle.cos(), angle.sin()], -1)
        elif kernels.runs(state.pos, state.tasks) and s.current is None:
            return self.settle(state, kernels.move(state.pos, actions, self.moves, state.alive))
        else:
            delta = self.moves[actions.long()]
        if s.current is not None:
            delta = delta + self.drift + (state.pos - self.base) @ self.drift_gradient.T
        return self.settle(state, state.pos + delta * state.alive.unsqueeze(-1))

    def settle(self, state: MOPBSState, pos: torch.Tensor) -> MOPBSState:
        """The rest of a step once its agents stand at ``pos`` (B, N, 2): what :meth:`step` does
        after the moves, and what a counterfactual of the step (an agent held back or taken out)
        is computed with."""
        s = self.scenario
        if kernels.runs(pos, state.tasks):
            alive, done = kernels.settle(
                pos, state.alive, state.done_tasks, state.tasks, self.base, s.comm_range, s.task_radius
            )
            return MOPBSState(pos, alive, done, state.tasks, state.t + 1)
        # 2. An alive agent within task_radius completes a task, once and forever.
        done = state.done_tasks | self.agents_at_tasks(pos, state.alive, state.tasks).any(-2)
        # 3. Agents outside the base's connected component die, permanently.
        alive = reachable(pos, state.alive, self.base, s.comm_range)
        return MOPBSState(pos, alive, done, state.tasks, state.t + 1)

    def agents_at_tasks(self, pos: torch.Tensor, alive: torch.Tensor, tasks: torch.Tensor) -> torch.Tensor:
        """(B, N, K) bool: alive agent n lies within task_radius of task k."""
        return (distances(pos, tasks) <= self.scenario.task_radius) & alive.unsqueeze(-1)

    def terminated(self, state: MOPBSState) -> torch.Tensor:
        """(B,) bool: every agent is dead."""
        return ~state.alive.any(-1)

    def truncated(self, state: MOPBSState) -> bool | torch.Tensor:
        """The horizon is reached: one bool for a batch in lock-step, (B,) for per-episode times."""
        return state.t >= self.horizon

    def global_reward(self, state: MOPBSState) -> torch.Tensor:
        """(B,) G = tasks completed + agents alive."""
        return (state.done_tasks.sum(-1) + state.alive.sum(-1)).to(self.dtype)

    def observe(self, state: MOPBSState) -> torch.Tensor:
        """(B, obs_dim) observation: per agent (x, y) relative to the base / obs_scale and the alive
        flag, agent after agent; then the optional task flags, task positions, each agent's nearest
        incomplete task (the base once all are done) and remaining time."""
        s = self.scenario
        b = state.batch_size
        if kernels.runs(state.pos, state.tasks):
            t = torch.as_tensor(state.t, dtype=self.dtype).expand(b)
            return kernels.observe(state.pos, state.alive, state.done_tasks, state.tasks, t, self.base, s)
        rel = (state.pos - self.base) / s.obs_scale
        parts = [torch.cat([rel, state.alive.unsqueeze(-1).to(self.dtype)], -1).flatten(1)]
        if s.obs_task_flags:
            parts.append(state.done_tasks.to(self.dtype))
        if s.obs_task_positions:
            parts.append(((state.tasks - self.base) / s.obs_scale).flatten(1))
        if s.obs_nearest_task:
            _, nearest = nearest_open_task(state.pos, state.tasks, state.done_tasks, self.base)
            parts.append(((nearest - self.base) / s.obs_scale).flatten(1))
        if s.obs_time:
            t = torch.as_tensor(state.t, device=self.device, dtype=self.dtype).expand(b)
            parts.append((1.0 - t / s.horizon).unsqueeze(-1))
        return torch.cat(parts, -1)

    # --- the domain protocol (erl_sb3.domains.base.Domain) ---------------------------------------
    def draw(self, episodes: int, generator: torch.Generator) -> MOPBSState:
        """``episodes`` new episodes, their task positions drawn from ``generator``."""
        return self.reset(episodes, generator=generator)

    def start(self, drawn: MOPBSState, copies: int) -> MOPBSState:
        """``copies`` of the E episodes ``drawn`` (any state of E episodes), policy-major."""
        t = drawn.t.repeat(copies) if isinstance(drawn.t, torch.Tensor) else drawn.t
        return MOPBSState(*(x.repeat(copies, *[1] * (x.dim() - 1)) for x in drawn[:4]), t)

    def alive(self, state: MOPBSState) -> torch.Tensor:
        return state.alive

    def scores(self, history: list[MOPBSState], alive_t: torch.Tensor) -> torch.Tensor:
        """(B, 4) G, tasks completed, agents connected at the end, and the reach."""
        state = history[-1]
        return torch.stack(
            [
                self.global_reward(state),
                state.done_tasks.sum(-1).float(),
                state.alive.sum(-1).float(),
                self.reach(history, alive_t),
            ],
            1,
        )

    def reach(self, history: list[MOPBSState], alive_t: torch.Tensor) -> torch.Tensor:
        """(B,) the mean reach of each episode's tasks: 1 once done, else the share of its distance
        from the base that the closest alive agent covered at any step (0 if none ever left the
        base in its direction)."""
        state = history[-1]
        closest = self.closest_approach(history, alive_t, state.tasks)  # (B, K)
        start = (state.tasks - self.base).norm(dim=-1)  # (B, K) distance of each task from the base
        covered = (1.0 - closest / start.clamp_min(self.scenario.task_radius)).clamp(0.0, 1.0)
        return torch.where(state.done_tasks, 1.0, covered).mean(-1)

    @staticmethod
    def closest_approach(
        history: list[MOPBSState], alive_t: torch.Tensor, tasks: torch.Tensor
    ) -> torch.Tensor:
        """(B, K) the closest any alive agent came to each task over the episode. A few distance
        computations over blocks of steps cost less than one per step; blocks keep the memory
        bounded (a whole 10^5-episode history at once took gigabytes)."""
        b, n, k = history[0].pos.shape[0], history[0].pos.shape[1], tasks.shape[1]
        closest = torch.full((b, k), math.inf, device=tasks.device)
        if kernels.runs(tasks, closest):  # one pass a step over the positions, nothing stacked
            for h, alive in zip(history, alive_t, strict=True):
                kernels.closest_approach(h.pos, alive, tasks, closest)
            return closest
        steps = max(1, MOPBSSimulator.REACH_BLOCK // max(1, b * n * k))  # b = 0: nothing to do
        for i in range(0, len(history), steps):
            pos = torch.stack([h.pos for h in history[i : i + steps]])  # (S, B, N, 2)
            d = distances(pos, tasks.expand(len(pos), -1, -1, -1))
            d = d.masked_fill_(~alive_t[i : i + steps].unsqueeze(-1), math.inf)
            closest = torch.minimum(closest, d.amin(2).amin(0))
        return closest

    def hold(self, new: MOPBSState, old: MOPBSState, active: torch.Tensor) -> MOPBSState:
        """``new`` for the (B,) ``active`` episodes, ``old`` for the others (past their horizon)."""
        return MOPBSState(
            torch.where(active[:, None, None], new.pos, old.pos),
            torch.where(active[:, None], new.alive, old.alive),
            torch.where(active[:, None], new.done_tasks, old.done_tasks),
            old.tasks,
            torch.where(active, new.t, old.t),
        )

    def spec(self) -> dict[str, Any]:
        return {"domain": self.name, "scenario": self.scenario.to_dict()}
