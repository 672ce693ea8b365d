"""Batched population evaluation: k policies x E episodes in one simulation, one forward per step."""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn
from torch.func import functional_call, vmap

from erl_sb3.rewards.base import RewardFunction
from erl_sb3.sim.core import N_ACTIONS, MOPBSSimulator, MOPBSState


class Transitions(NamedTuple):
    """Flat transitions (T, ...) of a batched rollout, ready for ``extend_batch``."""

    observations: torch.Tensor
    actions: torch.Tensor
    next_observations: torch.Tensor
    rewards: torch.Tensor
    dones: torch.Tensor
    alive: torch.Tensor


class Evaluation(NamedTuple):
    fitness: torch.Tensor  # (k,) mean G over the episodes
    episode_fitness: torch.Tensor  # (k, E) G of every episode
    tasks: torch.Tensor  # (k,) mean tasks completed
    agents_alive: torch.Tensor  # (k,) mean agents connected at the end
    env_steps: int  # episode-steps simulated while at least one agent was alive
    transitions: Transitions | None
    final: MOPBSState  # last state of the whole batch (policy-major: row = policy * E + episode)
    history: list[MOPBSState] | None


class PopulationEvaluator:
    """Runs a population of flat parameter vectors of ``q_net`` (a :class:`MultiHeadQNetwork`)
    greedily on ``sim``: every policy meets the same E episodes (common random task draws)."""

    def __init__(self, sim: MOPBSSimulator, q_net: nn.Module, reward: RewardFunction | None = None) -> None:
        self.sim = sim
        self.reward = reward
        self.net = q_net
        self.names = [n for n, _ in q_net.named_parameters()]
        self.shapes = [p.shape for p in q_net.parameters()]
        self.sizes = [p.numel() for p in q_net.parameters()]
        self.dim = sum(self.sizes)
        self._forward = vmap(self._single, in_dims=(0, 0))

    def _single(self, params: dict[str, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        return functional_call(self.net, params, (obs,))

    def unflatten(self, pop: torch.Tensor) -> dict[str, torch.Tensor]:
        """Stacked parameters {name: (k, *shape)} from the (k, D) population."""
        if pop.dim() != 2 or pop.shape[1] != self.dim:
            raise ValueError(f"population has shape {tuple(pop.shape)}, expected (k, {self.dim})")
        chunks = torch.split(pop, self.sizes, dim=1)
        return {n: c.reshape(len(pop), *s) for n, c, s in zip(self.names, chunks, self.shapes, strict=True)}

    def q_values(self, params: dict[str, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        """(k, E, N, A) Q-values of every policy on its own episodes' observations (k, E, obs_dim)."""
        return self._forward(params, obs)

    @torch.no_grad()
    def evaluate(
        self,
        pop: torch.Tensor,
        episodes: int,
        generator: torch.Generator,
        epsilon: float = 0.0,
        collect: bool = False,
        keep_history: bool = False,
    ) -> Evaluation:
        """Roll every policy of ``pop`` (k, D) for ``episodes`` episodes in one batch."""
        sim, k = self.sim, pop.shape[0]
        params = self.unflatten(pop.to(sim.device, torch.float32))
        first = sim.reset(episodes, generator=generator)
        tasks = first.tasks.repeat(k, 1, 1)  # the same E task draws for every policy
        state = sim.reset(k * episodes)._replace(tasks=tasks)
        history = [state] if keep_history else None
        steps, rows = 0, []
        obs = sim.observe(state)
        while not sim.truncated(state):
            live = state.alive.any(-1)
            if not bool(live.any()):
                break
            q = self.q_values(params, obs.view(k, episodes, -1))
            actions = q.argmax(-1).view(k * episodes, -1)
            if epsilon > 0:
                explore = torch.rand(actions.shape, generator=generator) < epsilon
                random = torch.randint(N_ACTIONS, actions.shape, generator=generator)
                actions = torch.where(explore.to(sim.device), random.to(sim.device), actions)
            nxt = sim.step(state, actions)
            next_obs = sim.observe(nxt)
            steps += int(live.sum())
            if collect:
                r = self.reward(sim, state, actions, nxt)
                rows.append(
                    (obs[live], actions[live], next_obs[live], r[live], ~nxt.alive[live], state.alive[live])
                )
            state, obs = nxt, next_obs
            if keep_history:
                history.append(state)
        transitions = Transitions(*(torch.cat(parts) for parts in zip(*rows, strict=True))) if rows else None
        if transitions is not None and self.reward is not None:
            # Checked once per batch, however cheap the plugin's own checks were kept.
            self.reward.check(transitions.rewards, tuple(transitions.alive.shape), "in a population rollout")
        g = sim.global_reward(state).view(k, episodes)
        tasks_done = state.done_tasks.sum(-1).float().view(k, episodes)
        alive = state.alive.sum(-1).float().view(k, episodes)
        return Evaluation(
            g.mean(1).cpu(),
            g.cpu(),
            tasks_done.mean(1).cpu(),
            alive.mean(1).cpu(),
            steps,
            transitions,
            state,
            history,
        )
