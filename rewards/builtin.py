"""The built-in rewards. They register through the ``erl_sb3.rewards`` entry points."""

from __future__ import annotations

import torch
from erl_sb3.rewards.base import Param, RewardFunction

from erl_sb3.domains.mopbs.core import nearest_open_task, nearest_other_agent


class NoReward(RewardFunction):
    """No dense reward: the trainer takes no gradient step, so MERL runs as the EA-only baseline."""

    name = "none"
    dense = False

    def compute(self, sim, prev, actions, state):  # noqa: D102
        return torch.zeros(state.alive.shape, dtype=sim.dtype, device=sim.device)


class L1Reward(RewardFunction):
    """L1, keep an optimal spacing: exp(-(d_min - dist_opt)^2 / (2 scale^2)).

    d_min is the distance to the nearest other alive agent, or to the base when no other agent is
    alive.
    """

    name = "l1"
    domains = ("mopbs",)
    params = {
        "dist_opt": Param(15000.0, low=0.0, tune=(2000.0, 20000.0), doc="preferred spacing"),
        "scale": Param(3000.0, low=1e-6, tune=(500.0, 10000.0), log=True, doc="width of the Gaussian"),
    }

    def compute(self, sim, prev, actions, state):  # noqa: D102
        d_min = nearest_other_agent(state.pos, state.alive, sim.base)
        return torch.exp(-((d_min - self.dist_opt) ** 2) / (2 * self.scale**2))


class L2Reward(RewardFunction):
    """L2, go to tasks: exp(-d_task / distance_scalar), d_task = distance to the nearest incomplete
    task; 0 once every task is complete."""

    name = "l2"
    domains = ("mopbs",)
    params = {
        "distance_scalar": Param(10000.0, low=1e-6, tune=(1000.0, 50000.0), log=True, doc="decay length"),
    }

    def compute(self, sim, prev, actions, state):  # noqa: D102
        d_task, _ = nearest_open_task(state.pos, state.tasks, state.done_tasks, sim.base)
        return torch.exp(-d_task / self.distance_scalar)  # exp(-inf) = 0 when all are done


class MixReward(RewardFunction):
    """A weighted sum of L1 and L2, ``l1_weight * L1 + l2_weight * L2``, with their parameters:
    spacing that keeps relays in range plus a pull towards the open tasks, so chains form
    towards tasks rather than agents running out alone."""

    name = "mix"
    domains = ("mopbs",)
    params = {
        "l1_weight": Param(1.0, low=0.0, tune=(0.0, 2.0)),
        "l2_weight": Param(1.0, low=0.0, tune=(0.0, 2.0)),
        **L1Reward.params,
        **L2Reward.params,
    }

    def __init__(self, debug: bool = False, **kwargs) -> None:
        super().__init__(debug=debug, **kwargs)
        self.l1 = L1Reward(dist_opt=self.dist_opt, scale=self.scale)
        self.l2 = L2Reward(distance_scalar=self.distance_scalar)

    def compute(self, sim, prev, actions, state):  # noqa: D102
        return self.l1_weight * self.l1.compute(sim, prev, actions, state) + self.l2_weight * self.l2.compute(
            sim, prev, actions, state
        )


class EventsReward(RewardFunction):
    """Events, aligned with G: per agent, ``task_reward`` for each task it completes this step and
    ``-loss_penalty`` on the step it is lost, 0 otherwise.

    G counts each task once and each lost agent as one point less, so over an episode the agents'
    events sum to G - N when each task is reached by one agent on its completion step (agents that
    reach a task together are each paid). An agent that completes a task and is lost on the same
    step gets both.
    """

    name = "events"
    domains = ("mopbs",)
    pays_on_death = True
    params = {
        "task_reward": Param(1.0, low=0.0, tune=(0.1, 10.0), log=True, doc="per task completed"),
        "loss_penalty": Param(1.0, low=0.0, tune=(0.1, 10.0), log=True, doc="when the agent is lost"),
    }

    def compute(self, sim, prev, actions, state):  # noqa: D102
        new = state.done_tasks & ~prev.done_tasks  # (B, K) completed on this step
        # Who stood at a task is asked only of the episodes that completed one, few on any step
        # (tens of a default generation's 2e5 episode-steps): its labels then cost a fifth.
        rows = new.any(-1).nonzero().squeeze(1)
        completed = torch.zeros(state.alive.shape, dtype=sim.dtype, device=sim.device)
        if len(rows):
            at_task = sim.agents_at_tasks(state.pos[rows], prev.alive[rows], state.tasks[rows])
            completed[rows] = (at_task & new[rows].unsqueeze(-2)).sum(-1).to(sim.dtype)
        lost = prev.alive & ~state.alive
        return self.task_reward * completed - self.loss_penalty * lost.to(sim.dtype)


class GlobalReward(RewardFunction):
    """The sparse global reward: G given to every (alive) agent on the last step, 0 before.

    As a team reward (the env's scalar) it is G once, on the last step, so that an episode's return
    is exactly G, also when every agent is lost.
    """

    name = "global"
    domains = ("mopbs",)

    def compute(self, sim, prev, actions, state):  # noqa: D102
        return self._on_last_step(sim, state).unsqueeze(-1).expand_as(state.pos[..., 0]).contiguous()

    def team_reward(self, sim, prev, state, agent_rewards):
        """G once, on the last step: an episode's return is exactly G."""
        return self._on_last_step(sim, state)

    @staticmethod
    def _on_last_step(sim, state) -> torch.Tensor:
        last = sim.terminated(state) | sim.truncated(state)
        return torch.where(last, sim.global_reward(state), torch.zeros((), device=sim.device))


class DifferenceReward(RewardFunction):
    """Difference reward D_i = G(z) - G(z without agent i), per step.

    "Without agent i" is formed on this step's transition: agent i is taken out of the alive set
    before this step's task completions and connectivity check, so it completes no task this step,
    relays no one and is not counted alive; tasks done before this step stay done. D_i is therefore
    1 for staying alive, plus the agents that survive only through i's relay, plus the tasks that
    only i completed this step. All N counterfactuals run as one batch.
    """

    name = "difference"
    domains = ("mopbs",)

    def compute(self, sim, prev, actions, state):  # noqa: D102
        b, n = state.alive.shape
        without = prev.alive.unsqueeze(-2) & ~torch.eye(n, dtype=torch.bool, device=sim.device)  # (B, i, N)
        each = _per_agent(prev, n)._replace(alive=without.flatten(0, 1))  # B * i counterfactuals
        settled = sim.settle(each, state.pos.repeat_interleave(n, 0))
        return sim.global_reward(state).unsqueeze(-1) - sim.global_reward(settled).view(b, n)


class TeamEventsReward(RewardFunction):
    """G's events with credit for the team: D_i = G(z) - G(z with agent i's move undone), a
    difference reward on this step's events, the counterfactual agent holding its previous position.

    A move is credited with every event of the step it makes happen: +1 for each task it alone
    completes, +1 for each agent (itself included) that stays connected only because of it, so a
    relay is paid for the tips it keeps in range, and -1 for each agent it loses, so a relay that
    walks out of the chain pays for its tip. A move that changes nothing of G gets 0, so most steps
    pay nothing, as with ``events``. Summed over the agents a step's rewards equal G's change when
    each event has one mover behind it; an event two moves make (two agents reaching a task
    together) pays neither, one either move alone makes pays both. All N counterfactuals run as
    one batch.
    """

    name = "team_events"
    domains = ("mopbs",)
    pays_on_death = True

    def compute(self, sim, prev, actions, state):  # noqa: D102
        b, n = state.alive.shape
        undone = torch.eye(n, dtype=torch.bool, device=sim.device).unsqueeze(-1)  # (i, N, 1)
        pos = torch.where(undone, prev.pos.unsqueeze(-3), state.pos.unsqueeze(-3)).flatten(
            0, 1
        )  # (B * i, N, 2)
        settled = sim.settle(_per_agent(prev, n), pos)
        return sim.global_reward(state).unsqueeze(-1) - sim.global_reward(settled).view(b, n)


def _per_agent(state, n: int):  # noqa: ANN001, ANN202 (an MOPBSState)
    """``state`` with each episode repeated ``n`` times, one copy per agent's counterfactual."""
    return state._replace(
        **{k: getattr(state, k).repeat_interleave(n, 0) for k in ("pos", "alive", "done_tasks", "tasks")}
    )


class EnvReward(RewardFunction):
    """The simulator's own per-agent rewards (VMAS's, say): what the domain gave for the step
    (:meth:`~erl_sb3.domains.base.Domain.env_rewards`), for a domain that gives them."""

    name = "env"
    uses_env_rewards = True
    pays_on_death = True  # the step that ends an episode (navigation: every agent on its goal) pays

    def compute(self, sim, prev, actions, state):  # noqa: D102 - see RewardFunction.compute
        return sim.env_rewards(state)
