"""Batched population evaluation: k policies x E episodes of a domain in one simulation, one forward
per step."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import torch
from torch import nn

from erl_sb3.domains.base import Domain
from erl_sb3.dqn.stacked import Layers, StackedQ
from erl_sb3.rewards.base import RewardFunction
from erl_sb3.td3.policies import MultiHeadActor, domain_actions
from erl_sb3.utils import kernels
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
    scores: torch.Tensor  # (k, M) per policy, each of the domain's score_names averaged over its episodes
    episode_scores: torch.Tensor  # (k, E, M) every episode's scores
    names: tuple[str, ...]  # the domain's score_names: the team fitness first
    env_steps: int  # episode-steps simulated while at least one agent was alive
    batch_steps: int  # steps the whole batch advanced (each one simulates every episode)
    transitions: Transitions | None
    final: Any  # last state of the whole batch (policy-major: row = policy * E + episode)
    history: list[Any] | None

    @property
    def fitness(self) -> torch.Tensor:
        """(k,) the mean team fitness (MOP-BS: G) over the episodes."""
        return self.scores[:, 0]

    @property
    def episode_fitness(self) -> torch.Tensor:
        """(k, E) the team fitness of every episode."""
        return self.episode_scores[..., 0]

    def score(self, name: str) -> torch.Tensor:
        """(k,) the mean of the score ``name`` (one of :attr:`names`)."""
        if name not in self.names:
            raise KeyError(f"no score {name!r}: this domain's scores are {', '.join(self.names)}")
        return self.scores[:, self.names.index(name)]

    @property
    def tasks(self) -> torch.Tensor:
        """(k,) MOP-BS: mean tasks completed."""
        return self.score("tasks")

    @property
    def agents_alive(self) -> torch.Tensor:
        """(k,) MOP-BS: mean agents connected at the end."""
        return self.score("alive")

    @property
    def reach(self) -> torch.Tensor:
        """(k,) MOP-BS: mean over episodes and tasks of how close alive agents came, in [0, 1]."""
        return self.score("reach")


class PopulationEvaluator:
    """Runs a population of flat parameter vectors of ``q_net`` (a :class:`MultiHeadQNetwork`, or on
    a continuous domain a :class:`~erl_sb3.td3.policies.MultiHeadActor`) greedily on ``domain``
    (any :class:`~erl_sb3.domains.base.Domain`): every policy meets the same E episodes where the
    domain can start them so (common random numbers).

    The forward pass is :class:`~erl_sb3.dqn.stacked.StackedQ` (``q``): each ``nn.Linear`` one
    batched ``baddbmm`` over the population, linear heads fused into a single product, so one step
    costs a handful of ops for any k.

    ``compile=True`` runs greedy rollouts (``epsilon=0``) through ``torch.compile`` in blocks of
    ``chunk`` steps (forward and simulator step, fused by inductor), with the same results as the
    plain path, on a domain whose states are plain tensors (``Domain.compilable``); where compiling
    fails (no C++ compiler, say) it warns once and runs plain. Each new population size compiles
    again (tens of seconds): it pays only over many evaluations of one size (``python -m
    erl_sb3.bench compile``).
    """

    def __init__(
        self,
        domain: Domain,
        q_net: nn.Module,
        reward: RewardFunction | None = None,
        compile: bool = False,
        chunk: int = 10,
    ) -> None:
        self.sim = domain
        self.reward = reward
        self.chunk = chunk
        self._compiled = (
            torch.compile(self._greedy_steps, dynamic=False) if compile and domain.compilable else None
        )
        if domain.continuous != isinstance(q_net, MultiHeadActor):
            raise ValueError(
                f"the {domain.name} domain's actions are "
                f"{_continuous_kind(domain.action_size) if domain.continuous else 'discrete'}, and "
                f"{type(q_net).__name__} acts with {'discrete actions' if domain.continuous else 'continuous ones'}: "
                "give a MultiHeadActor (MultiHeadTD3) for continuous actions, a MultiHeadQNetwork "
                "(MultiHeadDQN) for discrete ones"
            )
        if domain.continuous and q_net.action_size != domain.action_size:
            raise ValueError(
                f"the {domain.name} domain's actions are {_continuous_kind(domain.action_size)}, and the "
                f"actor's are {_continuous_kind(q_net.action_size)}: build it on the domain's spaces "
                "(policy_kwargs action_size)"
            )
        self.q = StackedQ(q_net)
        if q_net.observation_space.shape != (domain.obs_dim,):
            raise ValueError(
                f"the network reads observations of shape {q_net.observation_space.shape}, the "
                f"{domain.name} domain gives ({domain.obs_dim},)"
            )

    def draw(self, episodes: int, generator: torch.Generator) -> Any:
        """What ``episodes`` new episodes start from (:meth:`Domain.draw`), for ``start=``."""
        return self.sim.draw(episodes, generator)

    def _act(self, layers: Layers, obs: torch.Tensor, k: int, episodes: int) -> torch.Tensor:
        """Every policy's greedy joint action (k * E, N) on its episodes' observations: the best of
        the discrete actions, or, where the domain is continuous, the angle of each agent's heading
        or a box's values (k * E, N * d) (an actor's heads, :class:`~erl_sb3.td3.policies.MultiHeadActor`)."""
        q = self.q.q_values(layers, obs.view(k, episodes, -1))
        if self.sim.continuous:
            return domain_actions(q, self.sim.action_size, self.sim.action_bound).view(k * episodes, -1)
        # torch: max() is faster than argmax()
        return (kernels.argmax(q) if kernels.runs(q) else q.max(-1).indices).view(k * episodes, -1)

    def _rollout(
        self, layers: Layers, state: Any, k: int, episodes: int,
        epsilon: float | torch.Tensor, generator: torch.Generator | None, collect: bool = True,
    ) -> tuple[list[Any], list[torch.Tensor], list[torch.Tensor]]:  # fmt: skip
        """(states, observations, actions) of the rollout, step by step until every agent is lost
        or the horizon; ``epsilon`` is one rate or a (k * E, 1) rate per episode. Without
        ``collect`` only the last observation is kept and no action: only collected transitions
        need them."""
        sim = self.sim
        history, obs, actions_t = [state], [sim.observe(state)], []
        explores = bool((torch.as_tensor(epsilon) > 0).any())
        per_row = isinstance(state.t, torch.Tensor)  # episodes at their own times: each stops at its horizon
        while not sim.all_truncated(state) and bool(sim.alive(state).any()):
            actions = self._act(layers, obs[-1], k, episodes)
            if explores:
                explore = torch.rand(actions.shape, generator=generator) < epsilon
                random = sim.random_actions(actions.shape, generator)
                actions = torch.where(explore.to(sim.device), random.to(sim.device), actions)
            state = (
                sim.hold(sim.step(state, actions), state, ~sim.truncated(state))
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
        self, layers: Layers, fields: tuple[torch.Tensor, ...], t: torch.Tensor, k: int, episodes: int, steps: int,
    ) -> tuple[torch.Tensor, ...]:  # fmt: skip
        """``steps`` greedy steps from the state of tensors ``fields`` at time ``t``: the stacked
        observations before each step, the actions, and each field after each step (what
        torch.compile fuses)."""
        state = self._state_type(*fields, t)
        out: list[list[torch.Tensor]] = [[] for _ in range(2 + len(fields))]
        for _ in range(steps):
            obs = self.sim.observe(state)
            actions = self._act(layers, obs, k, episodes)
            state = self.sim.step(state, actions)
            for bucket, value in zip(out, (obs, actions, *state[:-1]), strict=True):
                bucket.append(value)
        return tuple(torch.stack(b) for b in out)

    def _rollout_compiled(
        self, layers: Layers, state: Any, k: int, episodes: int
    ) -> tuple[list[Any], list[torch.Tensor], list[torch.Tensor]]:
        """The plain rollout's (states, observations, actions), run in compiled blocks of ``chunk``
        steps; a block that goes past the step where every agent is lost is cut there."""
        sim = self.sim
        history, obs, actions_t = [state], [], []
        self._state_type = type(state)
        while not sim.truncated(state) and bool(sim.alive(state).any()):
            steps = min(self.chunk, sim.horizon - state.t)
            t = torch.tensor(state.t, device=sim.device)
            try:
                block = self._compiled(layers, tuple(state[:-1]), t, k, episodes, steps)
            except Exception as e:
                warn_compile_failed(e, "evaluating without it")
                self._compiled = None
                rest, rest_obs, rest_actions = self._rollout(layers, state, k, episodes, 0.0, None)
                return history + rest[1:], obs + rest_obs, actions_t + rest_actions
            for o, a, *fields in zip(*block, strict=True):
                state = self._state_type(*fields, state.t + 1)
                history.append(state)
                obs.append(o)
                actions_t.append(a)
                if not bool(sim.alive(state).any()):
                    break
        obs.append(sim.observe(state))
        return history, obs, actions_t

    def _transitions(
        self, history: list[Any], obs: list[torch.Tensor], actions_t: list[torch.Tensor],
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

    def _check_collect(self, collect: bool) -> None:
        if collect and self.reward is None:
            raise ValueError("collect=True needs the evaluator's reward, to label the transitions")

    def live_steps(self, history: list[Any]) -> tuple[torch.Tensor, torch.Tensor]:
        """(T + 1, B, N) the alive flags of a rollout, and (T, B) its steps that count: a transition
        counts while at least one agent of its episode lives (the collected ones, in this order),
        and, for episodes at their own times, before its horizon (after it, a row is held)."""
        alive_t = torch.stack([self.sim.alive(h) for h in history])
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
        start: Any = None,
    ) -> Evaluation:
        """Roll every policy of ``pop`` (k, D) for ``episodes`` episodes in one batch. The episodes
        start from ``start``, what :meth:`draw` gave (the same episodes as an earlier evaluation's),
        or, where the domain's states are values, any state of E episodes (a history entry of an
        earlier evaluation, or episodes at their own times, each held once it reaches the
        horizon); else from a new draw of ``generator``. Each agent acts at random with probability
        ``epsilon``: one rate, or (k,) one per policy."""
        sim, k = self.sim, pop.shape[0]
        self._check_collect(collect)
        epsilon = _per_row(epsilon, k, episodes)
        layers = self.q.layers(pop.to(sim.device, torch.float32))
        if start is None:
            start = sim.draw(episodes, generator)
        state = sim.start(start, k)
        if getattr(state, "batch_size", k * episodes) != k * episodes:
            raise ValueError(f"start holds {state.batch_size // k} episodes, expected {episodes}")
        if (
            self._compiled is not None
            and not bool((torch.as_tensor(epsilon) > 0).any())
            and not isinstance(state.t, torch.Tensor)
        ):
            history, obs, actions_t = self._rollout_compiled(layers, state, k, episodes)
        else:
            history, obs, actions_t = self._rollout(layers, state, k, episodes, epsilon, generator, collect)
        alive_t, live = self.live_steps(history)
        transitions = (
            self._transitions(history, obs, actions_t, alive_t, live) if collect and actions_t else None
        )
        columns = sim.scores(history, alive_t)  # (k * E, M)
        # Each column contiguous, as its own (k, E) tensor: a strided view's mean sums in another order.
        per_episode = [columns[:, j].reshape(k, episodes).contiguous() for j in range(columns.shape[1])]
        return Evaluation(
            torch.stack([c.mean(1) for c in per_episode], 1).cpu(),
            torch.stack(per_episode, -1).cpu(),
            sim.score_names,
            int(live.sum()),
            len(history) - 1,
            transitions,
            history[-1],
            history if keep_history else None,
        )


def _per_row(epsilon: float | torch.Tensor, k: int, episodes: int) -> float | torch.Tensor:
    """``epsilon`` as :meth:`PopulationEvaluator.evaluate` applies it: one rate, or (k,) rates
    repeated to (k * E, 1), one per episode row (rows are policy-major)."""
    if not isinstance(epsilon, torch.Tensor):
        return epsilon
    if epsilon.shape != (k,):
        raise ValueError(f"epsilon has shape {tuple(epsilon.shape)}, expected one rate or ({k},)")
    return epsilon.float().cpu().repeat_interleave(episodes)[:, None]


def _continuous_kind(action_size: int | None) -> str:
    return "headings" if action_size is None else f"{action_size} values per agent"
