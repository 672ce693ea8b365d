"""The RL half of MERL behind one small interface: a :class:`Learner` turns the generation's champion
into a migrant, the vector that joins the next population.

Built-ins: ``clone`` (paper Algorithm 1: the DQN starts from the champion every generation),
``persistent`` (ERL: the DQN starts from the first champion and trains on across generations) and
``distill`` (a persistent critic whose migrant is the champion distilled towards it).
A config names one of these or a class of its own as ``package.module:Class``.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING

import torch

from erl_sb3.merl.variation import towards_critic
from erl_sb3.utils.imports import make_plugin, plugin_choices

if TYPE_CHECKING:
    from erl_sb3.merl.protocol import MERLRun as MERL


class Learner(abc.ABC):
    """How the RL half turns a champion into a migrant.

    ``migrate`` runs on the generations that migrate, after the population's rollouts are in
    ``merl.model.replay_buffer``. It returns a flat parameter vector of ``merl.model.q_net``'s
    shape; MERL then evaluates it, stores its rollout and lets it compete in the next generation.
    A learner's attributes go into the run's checkpoint as data (:func:`~erl_sb3.merl.checkpoint.plugin_state`),
    so keep its state small, in plain values and tensors (the DQN's weights and buffer are
    checkpointed already).
    """

    @abc.abstractmethod
    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        """The migrant's parameter vector, given the champion's ``champion`` (D,)."""


class CloneLearner(Learner):
    """Paper Algorithm 1: load the champion into the DQN, take its TD steps
    (:meth:`MERL.train_model`: ``dqn.gradient_steps``, or ``dqn.replay_ratio`` per new transition),
    and return the trained copy."""

    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        merl.model.vector_to_parameters(champion)
        merl.train_model()
        return merl.model.parameters_to_vector()


class PersistentLearner(Learner):
    """ERL's learner: the DQN is loaded with a champion only while it has taken no gradient step (the
    first migration), then keeps its own weights and trains on across generations."""

    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        if merl.model._n_updates == 0:
            merl.model.vector_to_parameters(champion)
        merl.train_model()
        return merl.model.parameters_to_vector()


class DistillLearner(PersistentLearner):
    """A persistent critic whose migrant is the champion distilled towards the critic's greedy
    actions on stored states (a margin loss in a trust region, ``merl.distill_*``): the champion's
    behaviour, moved where the critic disagrees with it, instead of the critic's own weights."""

    def migrate(self, merl: MERL, champion: torch.Tensor) -> torch.Tensor:
        super().migrate(merl, champion)
        return towards_critic(merl, champion[None].to(merl.device))[0]


#: The learners a config names by a short name, with what each does.
LEARNERS: dict[str, tuple[type[Learner], str]] = {
    "clone": (CloneLearner, "loaded with the champion every generation"),
    "persistent": (PersistentLearner, "loaded once, then trains on across generations"),
    "distill": (DistillLearner, "a persistent critic; the migrant is the champion distilled towards it"),
}

LearnerSpec = str | Learner | type[Learner]


def learner_choices() -> str:
    """The valid values of ``merl.rl_learner``, for error messages."""
    return plugin_choices(LEARNERS, Learner)


def make_learner(spec: LearnerSpec) -> Learner:
    """A learner from a name in :data:`LEARNERS`, ``module:Class``, a Learner class or an instance."""
    return make_plugin(spec, LEARNERS, Learner, "merl.rl_learner")
