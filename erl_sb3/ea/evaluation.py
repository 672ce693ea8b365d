"""Batched population evaluation: k policies x E episodes in one simulation, one forward per step."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import torch
from torch import nn

from erl_sb3.dqn.stacked import Layers, StackedQ
from erl_sb3.rewards.base import RewardFunction
from erl_sb3.sim import kernels
from erl_sb3.sim.core import N_ACTIONS, MOPBSSimulator, MOPBSState, distances
from erl_sb3.utils.compiling import warn_compile_failed


class Transitions(NamedTuple):
    """Flat transitions (T, ...) of a batched rollout, ready for ``extend_batch``."""

    observations: torch.Tensor
    actions: torch.Tensor
    next_observations: torch.Tensor
    rewards: torch.Tensor
    dones: torch.Tensor
    alive: torch.Tensor
    returns: torch.Tensor  # (T, N) each agent's reward summed from this step to the episode's end


class Evaluation(NamedTuple):
    fitness: torch.Tensor  # (k,) mean G over the episodes
    episode_fitness: torch.Tensor  # (k, E) G of every episode
    tasks: torch.Tensor  # (k,) mean tasks completed
    agents_alive: torch.Tensor  # (k,) mean agents connected at the end
    reach: torch.Tensor  # (k,) mean over episodes and tasks of how close alive agents came, in [0, 1]
    env_steps: int  # episode-steps simulated while at least one agent was alive
    batch_steps: int  # steps the whole batch advanced (each one simulates every episode)
    transitions: Transitions | None
    final: MOPBSState  # last state of the whole batch (policy-major: row = policy * E + episode)
    history: list[MOPBSState] | None

    @property
    def scores(self) -> torch.Tensor:
        """(k, 4) per policy: mean G, mean tasks completed, mean agents alive, mean reach."""
        return torch.stack([self.fitness, self.tasks, self.agents_alive, self.reach], 1)


class PopulationEvaluator:
    """Runs a population of flat parameter vectors of ``q_net`` (a :class:`MultiHeadQNetwork`)
    greedily on ``sim``: every policy meets the same E episodes (common random task draws).

    The forward pass is :class:`~erl_sb3.dqn.stacked.StackedQ` (``q``): each ``nn.Linear`` one
    batched ``baddbmm`` over the population, linear heads fused into a single product, so one step
    costs a handful of ops for any k.

    ``compile=True`` runs greedy rollouts (``epsilon=0``) through ``torch.compile`` in blocks of
    ``chunk`` steps (forward and simulator step, fused by inductor), with the same results as the
    plain path; where compiling fails (no C++ compiler, say) it warns once and runs plain. Each new
    population size compiles again (tens of seconds): it pays only over many evaluations of one
    size (``python -m erl_sb3.bench compile``).
    """

    def __init__(
        self,
        sim: MOPBSSimulator,
        q_net: nn.Module,
        reward: RewardFunction | None = None,
        compile: bool = False,
        chunk: int = 10,
    ) -> None:
        self.sim = sim
        self.reward = reward
        self.chunk = chunk
        self._compiled = torch.compile(self._greedy_steps, dynamic=False) if compile else None
        self.q = StackedQ(q_net)

    #: Elements of one (steps, B, N, K) distance block in :meth:`_closest_approach` (64 MiB).
    REACH_BLOCK = 2**24

    @staticmethod
    def _closest_approach(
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
        steps = max(1, PopulationEvaluator.REACH_BLOCK // max(1, b * n * k))  # b = 0: nothing to do
        for i in range(0, len(history), steps):
            pos = torch.stack([h.pos for h in history[i : i + steps]])  # (S, B, N, 2)
            d = distances(pos, tasks.expand(len(pos), -1, -1, -1))
            d = d.masked_fill_(~alive_t[i : i + steps].unsqueeze(-1), math.inf)
            closest = torch.minimum(closest, d.amin(2).amin(0))
        return closest

    def draw_tasks(self, episodes: int, generator: torch.Generator) -> torch.Tensor:
        """(E, K, 2) task positions of ``episodes`` new episodes (fixed ones draw nothing)."""
        return self.sim.reset(episodes, generator=generator).tasks

    def _act(self, layers: Layers, obs: torch.Tensor, k: int, episodes: int) -> torch.Tensor:
        """Every policy's greedy joint action (k * E, N) on its episodes' observations."""
        q = self.q.q_values(layers, obs.view(k, episodes, -1))  # torch: max() is faster than argmax()
        return (kernels.argmax(q) if kernels.runs(q) else q.max(-1).indices).view(k * episodes, -1)

    def _rollout(
        self, layers: Layers, state: MOPBSState, k: int, episodes: int,
        epsilon: float | torch.Tensor, generator: torch.Generator | None, collect: bool = True,
    ) -> tuple[list[MOPBSState], list[torch.Tensor], list[torch.Tensor]]:  # fmt: skip
        """(states, observations, actions) of the rollout, step by step until every agent is lost
        or the horizon; ``epsilon`` is one rate or a (k * E, 1) rate per episode. Without
        ``collect`` only the last observation is kept and no action: only collected transitions
        need them."""
        sim = self.sim
        history, obs, actions_t = [state], [sim.observe(state)], []
        explores = bool((torch.as_tensor(epsilon) > 0).any())
        per_row = isinstance(state.t, torch.Tensor)  # episodes at their own times: each stops at its horizon
        while not _all(sim.truncated(state)) and bool(state.alive.any()):
            actions = self._act(layers, obs[-1], k, episodes)
            if explores:
                explore = torch.rand(actions.shape, generator=generator) < epsilon
                random = torch.randint(N_ACTIONS, actions.shape, generator=generator)
                actions = torch.where(explore.to(sim.device), random.to(sim.device), actions)
            state = (
                _held(sim.step(state, actions), state, ~sim.truncated(state))
                if per_row
                else sim.step(state, actions)
            )
            history.append(state)
            if collect:
                obs.append(sim.observe(state))
                actions_t.append(actions)
            else:
                obs = [sim.observe(state)]
        return history, obs, actions_t

    def _greedy_steps(
        self, layers: Layers, pos: torch.Tensor, alive: torch.Tensor, done: torch.Tensor,
        tasks: torch.Tensor, t: torch.Tensor, k: int, episodes: int, steps: int,
    ) -> tuple[torch.Tensor, ...]:  # fmt: skip
        """``steps`` greedy steps from one state: the stacked observations before each step, the
        actions, and the positions, alive and done flags after each (what torch.compile fuses)."""
        state = MOPBSState(pos, alive, done, tasks, t)
        out: tuple[list, ...] = ([], [], [], [], [])
        for _ in range(steps):
            obs = self.sim.observe(state)
            actions = self._act(layers, obs, k, episodes)
            state = self.sim.step(state, actions)
            for bucket, value in zip(
                out, (obs, actions, state.pos, state.alive, state.done_tasks), strict=True
            ):
                bucket.append(value)
        return tuple(torch.stack(b) for b in out)

    def _rollout_compiled(
        self, layers: Layers, state: MOPBSState, k: int, episodes: int
    ) -> tuple[list[MOPBSState], list[torch.Tensor], list[torch.Tensor]]:
        """The plain rollout's (states, observations, actions), run in compiled blocks of ``chunk``
        steps; a block that goes past the step where every agent is lost is cut there."""
        sim = self.sim
        history, obs, actions_t = [state], [], []
        while not sim.truncated(state) and bool(state.alive.any()):
            steps = min(self.chunk, sim.horizon - state.t)
            t = torch.tensor(state.t, device=sim.device)
            try:
                block = self._compiled(
                    layers, state.pos, state.alive, state.done_tasks, state.tasks, t, k, episodes, steps
                )
            except Exception as e:
                warn_compile_failed(e, "evaluating without it")
                self._compiled = None
                rest, rest_obs, rest_actions = self._rollout(layers, state, k, episodes, 0.0, None)
                return history + rest[1:], obs + rest_obs, actions_t + rest_actions
            for o, a, pos, alive, done in zip(*block, strict=True):
                state = MOPBSState(pos, alive, done, state.tasks, state.t + 1)
                history.append(state)
                obs.append(o)
                actions_t.append(a)
                if not bool(alive.any()):
                    break
        obs.append(sim.observe(state))
        return history, obs, actions_t

    def _transitions(
        self, history: list[MOPBSState], obs: list[torch.Tensor], actions_t: list[torch.Tensor],
        alive_t: torch.Tensor, live: torch.Tensor,
    ) -> Transitions:  # fmt: skip
        """The rollout's transitions where ``live`` (T, B), labelled by the reward after the rollout:
        the same calls, in the same order, as step by step; checked once per batch, however cheap
        the plugin's own checks were kept. The episodes are complete, so each transition also gets
        its agents' returns: the rewards, while alive, summed from that step to the end."""
        assert self.reward is not None
        rewards_t = [
            self.reward(self.sim, s, a, n) for s, a, n in zip(history, actions_t, history[1:], strict=False)
        ]
        rewards = torch.stack(rewards_t)
        returns = (rewards * alive_t[:-1] * live.unsqueeze(-1)).flip(0).cumsum(0).flip(0)
        # Step by step, each step's live rows (found once): copies only what is kept, where one
        # gather over the whole stacked rollout cost 3x as much at 10^7 transitions (cache misses).
        where = [None if bool(row.all()) else row.nonzero().squeeze(1) for row in live]

        def rows(steps: Sequence[torch.Tensor]) -> torch.Tensor:
            return torch.cat(
                [x if w is None else x.index_select(0, w) for x, w in zip(steps, where, strict=True)]
            )

        transitions = Transitions(
            rows(obs[:-1]), rows(actions_t), rows(obs[1:]), rows(rewards),
            ~rows(alive_t[1:]), rows(alive_t[:-1]), rows(returns),
        )  # fmt: skip
        self.reward.check(transitions.rewards, tuple(transitions.alive.shape), "in a population rollout")
        return transitions

    def _reach(self, history: list[MOPBSState], alive_t: torch.Tensor, tasks: torch.Tensor) -> torch.Tensor:
        """(B,) the mean reach of each episode's tasks: 1 once done, else the share of its distance
        from the base that the closest alive agent covered at any step (0 if none ever left the
        base in its direction)."""
        sim, state = self.sim, history[-1]
        closest = self._closest_approach(history, alive_t, tasks)  # (B, K)
        start = (tasks - sim.base).norm(dim=-1)  # (B, K) distance of each task from the base
        covered = (1.0 - closest / start.clamp_min(sim.scenario.task_radius)).clamp(0.0, 1.0)
        return torch.where(state.done_tasks, 1.0, covered).mean(-1)

    def _check_collect(self, collect: bool) -> None:
        if collect and self.reward is None:
            raise ValueError("collect=True needs the evaluator's reward, to label the transitions")

    def live_steps(self, history: list[MOPBSState]) -> tuple[torch.Tensor, torch.Tensor]:
        """(T + 1, B, N) the alive flags of a rollout, and (T, B) its steps that count: a transition
        counts while at least one agent of its episode lives (the collected ones, in this order),
        and, for episodes at their own times, before its horizon (after it, a row is held)."""
        alive_t = torch.stack([h.alive for h in history])
        live = alive_t[:-1].any(-1)
        if isinstance(history[0].t, torch.Tensor):
            live &= torch.stack([h.t for h in history[:-1]]) < self.sim.horizon
        return alive_t, live

    @torch.no_grad()
    def evaluate(
        self,
        pop: torch.Tensor,
        episodes: int,
        generator: torch.Generator,
        epsilon: float | torch.Tensor = 0.0,
        collect: bool = False,
        keep_history: bool = False,
        tasks: torch.Tensor | None = None,
        start: MOPBSState | None = None,
    ) -> Evaluation:
        """Roll every policy of ``pop`` (k, D) for ``episodes`` episodes in one batch. The episodes'
        task positions (E, K, 2) are ``tasks``, or drawn from ``generator`` (:meth:`draw_tasks`);
        or every policy's episodes go on from ``start``, the E episodes' states, tasks included:
        a history entry of an earlier evaluation (one time ``t`` for all), or episodes at their own
        times ((E,) ``t``, each held once it reaches the horizon). Each agent acts at random with
        probability ``epsilon``: one rate, or (k,) one per policy."""
        sim, k = self.sim, pop.shape[0]
        self._check_collect(collect)
        epsilon = _per_row(epsilon, k, episodes)
        layers = self.q.layers(pop.to(sim.device, torch.float32))
        if start is not None:
            if start.batch_size != episodes:
                raise ValueError(f"start holds {start.batch_size} episodes, expected {episodes}")
            t = start.t.repeat(k) if isinstance(start.t, torch.Tensor) else start.t
            state = MOPBSState(*(x.repeat(k, *[1] * (x.dim() - 1)) for x in start[:4]), t)
        else:
            if tasks is None:
                tasks = self.draw_tasks(episodes, generator)
            # seed=0: the positions drawn here are replaced, and no fresh seed touches torch's global RNG.
            state = sim.reset(k * episodes, seed=0)._replace(tasks=tasks.repeat(k, 1, 1))
        tasks = state.tasks  # the same E task draws for every policy
        if (
            self._compiled is not None
            and not bool((torch.as_tensor(epsilon) > 0).any())
            and not isinstance(state.t, torch.Tensor)
        ):
            history, obs, actions_t = self._rollout_compiled(layers, state, k, episodes)
        else:
            history, obs, actions_t = self._rollout(layers, state, k, episodes, epsilon, generator, collect)
        state = history[-1]
        alive_t, live = self.live_steps(history)
        transitions = (
            self._transitions(history, obs, actions_t, alive_t, live) if collect and actions_t else None
        )
        g = sim.global_reward(state).view(k, episodes)
        tasks_done = state.done_tasks.sum(-1).float().view(k, episodes)
        alive = state.alive.sum(-1).float().view(k, episodes)
        reach = self._reach(history, alive_t, tasks).view(k, episodes)
        return Evaluation(
            g.mean(1).cpu(),
            g.cpu(),
            tasks_done.mean(1).cpu(),
            alive.mean(1).cpu(),
            reach.mean(1).cpu(),
            int(live.sum()),
            len(history) - 1,
            transitions,
            state,
            history if keep_history else None,
        )


def _held(new: MOPBSState, old: MOPBSState, active: torch.Tensor) -> MOPBSState:
    """``new`` for the (B,) ``active`` episodes, ``old`` for the others (past their horizon)."""
    return MOPBSState(
        torch.where(active[:, None, None], new.pos, old.pos),
        torch.where(active[:, None], new.alive, old.alive),
        torch.where(active[:, None], new.done_tasks, old.done_tasks),
        old.tasks,
        torch.where(active, new.t, old.t),
    )


def _all(flags: bool | torch.Tensor) -> bool:
    """One bool of a batch's flags: a batch in lock-step has one already."""
    return flags if isinstance(flags, bool) else bool(flags.all())


def _per_row(epsilon: float | torch.Tensor, k: int, episodes: int) -> float | torch.Tensor:
    """``epsilon`` as :meth:`PopulationEvaluator.evaluate` applies it: one rate, or (k,) rates
    repeated to (k * E, 1), one per episode row (rows are policy-major)."""
    if not isinstance(epsilon, torch.Tensor):
        return epsilon
    if epsilon.shape != (k,):
        raise ValueError(f"epsilon has shape {tuple(epsilon.shape)}, expected one rate or ({k},)")
    return epsilon.float().cpu().repeat_interleave(episodes)[:, None]
