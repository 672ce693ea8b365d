"""The RL half of MERL behind one small interface: a :class:`Learner` turns the generation's champion
into a migrant, the vector that joins the next population.

Built-ins: ``clone`` (paper Algorithm 1: the DQN starts from the champion every generation),
``persistent`` (ERL: the DQN starts from the first champion and trains on across generations) and
``distill`` (a persistent critic whose migrant is the champion distilled towards it) and
``portfolio`` (CERL's critics of several discounts and a Monte-Carlo one, trained together).
A config names one of these or a class of its own as ``package.module:Class``.
"""

from __future__ import annotations

import abc
import math
from typing import TYPE_CHECKING

import torch

from erl_sb3.dqn.td import StackedTD
from erl_sb3.merl.variation import towards_critic
from erl_sb3.utils.imports import make_plugin, plugin_choices

if TYPE_CHECKING:
    from erl_sb3.merl.protocol import MERLRun as MERL


class Learner(abc.ABC):
    """How the RL half turns a champion into a migrant.

    ``migrate`` runs on the generations that migrate, after the population's rollouts are in
    ``merl.model.replay_buffer``. It returns a flat parameter vector of ``merl.model.population_net``'s
    shape; MERL then evaluates it, stores its rollout and lets it compete in the next generation.
    A learner's attributes go into the run's checkpoint as data (:func:`~erl_sb3.merl.checkpoint.plugin_state`),
    so keep its state small, in plain values and tensors (the DQN's weights and buffer are
    checkpointed already).
    """

    #: Whether it works with any model's ``train`` and flat vectors, continuous actions
    #: (MultiHeadTD3) included; a learner that reads a DQN's Q-values leaves it False.
    continuous: bool = False

    @abc.abstractmethod
    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        """The migrant's parameter vector, given the champion's ``champion`` (D,)."""

    def scored(self, merl: MERL, scores: torch.Tensor) -> None:  # noqa: B027 (optional hook)
        """Told the migrant's scores (4,: G, tasks, agents alive, reach) once it was evaluated."""


class CloneLearner(Learner):
    """Paper Algorithm 1: load the champion into the DQN, take its TD steps
    (:meth:`MERL.train_model`: ``dqn.gradient_steps``, or ``dqn.replay_ratio`` per new transition),
    and return the trained copy."""

    continuous = True

    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        merl.model.vector_to_parameters(champion)
        merl.train_model()
        return merl.model.parameters_to_vector()


class PersistentLearner(Learner):
    """ERL's learner: the DQN is loaded with a champion only while it has taken no gradient step (the
    first migration), then keeps its own weights and trains on across generations."""

    continuous = True

    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        if merl.model._n_updates == 0:
            merl.model.vector_to_parameters(champion)
        merl.train_model()
        return merl.model.parameters_to_vector()


class DistillLearner(PersistentLearner):
    """A persistent critic whose migrant is the champion distilled towards the critic's greedy
    actions on stored states (a margin loss in a trust region, ``merl.distill_*``): the champion's
    behaviour, moved where the critic disagrees with it, instead of the critic's own weights."""

    continuous = True  # on headings the champion is distilled towards the actor's angles

    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        super().migrate(merl, champion)
        return towards_critic(merl, champion[None].to(merl.device))[0]


class PortfolioLearner(Learner):
    """CERL's portfolio (Khadka et al. 2019): persistent critics of discounts
    ``merl.portfolio_gammas`` and, with ``merl.portfolio_mc``, a Monte-Carlo one, all started from
    the first champion and trained on each migration in one stacked TD step
    (:class:`~erl_sb3.dqn.td.StackedTD`: the DQN's batches, loss and optimizer settings, at about
    one critic's dispatch cost).

    Why several: a task's reward arrives at least 29 steps after a trip starts, about 0.05 of its
    value at gamma 0.9; at 0.99 or 0.999 it stays within the horizon, for a slower, noisier TD
    target; the EA's episodes are complete, so the Monte-Carlo critic learns each agent's actual
    return of the rest of its episode instead. Which trade-off pays depends on the scenario, so
    the learner chooses by results: the migrant is the network of the critic with the highest
    UCB1 value on the G of its earlier migrants, ``mean_k + merl.portfolio_ucb * sqrt(2 ln n /
    n_k)`` (in units of G; each critic is tried once first). The chosen critic is also loaded into
    ``merl.model``, so the learner's exploration rollouts and critic-guided variations use it.
    """

    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        losses = self.train(merl, champion, merl.pending_steps())
        merl.model.last_loss = float(torch.stack(losses).double().mean()) if losses else math.nan
        self.chosen = self.choose(merl.config.portfolio_ucb)
        merl.model.vector_to_parameters(self.online[self.chosen])
        return self.online[self.chosen].clone()

    def train(self, merl: MERL, champion: torch.Tensor, steps: int) -> list[torch.Tensor]:
        """``steps`` stacked TD steps of every critic (each started from ``champion`` the first
        time); their losses, summed over the critics."""
        cfg, model = merl.config, merl.model
        k = len(cfg.portfolio_gammas) + cfg.portfolio_mc
        if getattr(self, "online", None) is None:  # the first migration: every critic from the champion
            start = champion.to(model.device)[None].expand(k, -1)
            self.online, self.target, self.state = start.clone(), start.clone(), {}
            self.counts, self.sums, self.chosen = [0] * k, [0.0] * k, 0
        gammas = torch.tensor([*cfg.portfolio_gammas, 1.0])[:k]  # the Monte-Carlo critic's (last) is unused
        monte_carlo = torch.arange(k) >= len(cfg.portfolio_gammas)
        td = StackedTD(model, self.online, self.target, gammas, monte_carlo, self.state or None)
        losses = td.train(steps, model.batch_size)
        self.online, self.target, self.state = td.result()
        return losses

    def scored(self, merl: MERL, scores: torch.Tensor) -> None:
        """The chosen critic's migrant scored ``scores`` (G first)."""
        self.counts[self.chosen] += 1
        self.sums[self.chosen] += float(scores[0])

    def choose(self, c: float) -> int:
        """UCB1's critic: the first untried one, else the highest mean plus its exploration bonus."""
        if 0 in self.counts:
            return self.counts.index(0)
        n = sum(self.counts)
        ucb = [
            s / k + c * math.sqrt(2 * math.log(n) / k) for s, k in zip(self.sums, self.counts, strict=True)
        ]
        return max(range(len(ucb)), key=ucb.__getitem__)


#: The learners a config names by a short name, with what each does.
LEARNERS: dict[str, tuple[type[Learner], str]] = {
    "clone": (CloneLearner, "loaded with the champion every generation"),
    "persistent": (PersistentLearner, "loaded once, then trains on across generations"),
    "distill": (DistillLearner, "a persistent critic; the migrant is the champion distilled towards it"),
    "portfolio": (
        PortfolioLearner,
        "critics of several discounts and a Monte-Carlo one; UCB picks the migrant",
    ),
}

LearnerSpec = str | Learner | type[Learner]


def learner_choices() -> str:
    """The valid values of ``merl.rl_learner``, for error messages."""
    return plugin_choices(LEARNERS, Learner)


def make_learner(spec: LearnerSpec) -> Learner:
    """A learner from a name in :data:`LEARNERS`, ``module:Class``, a Learner class or an instance."""
    return make_plugin(spec, LEARNERS, Learner, "merl.rl_learner")
