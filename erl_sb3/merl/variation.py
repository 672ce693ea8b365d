"""Critic-guided variation: the RL half's critic improves children, behind one small interface.

A :class:`Variation` rewrites a share (``merl.variation_share``) of each generation's children once
the learner has trained. Built-ins (each distills with a margin loss, :mod:`erl_sb3.merl.distill`):

* ``qfilter`` -- PDERL's Q-filtered distillation crossover (Bodnar et al. 2020): the child starts
  as the fitter parent and imitates, per stored state and agent, the parent whose action the
  critic values more. It replaces that child's SSNE crossover and mutation.
* ``critic`` -- CEM-RL's gradient steps on a share of the actors (Pourchot & Sigaud 2019), for
  discrete actions: the SSNE child is distilled towards the critic's greedy actions.
* ``pga`` -- PGA-MAP-Elites' policy-gradient operator (Nilsson & Cully 2021), for discrete
  actions: the child is replaced by an elite of the MAP-Elites archive (``ea.archive_share``),
  drawn uniformly over its cells, distilled towards the critic's greedy actions. With
  ``merl.variation_share=0.5`` half the children come from it and half from SSNE, whose second
  parents the archive lends, as PGA-MAP-Elites splits them between its two operators.

On headings (:class:`~erl_sb3.td3.MultiHeadTD3`) the critic's greedy actions are its actor's
angles, the Q-filter compares the first critic's Q_i of each parent's joint heading (taking agent
i's action from the parent whose joint action has the larger Q_i), and the distillation's loss is
the heading's (:func:`~erl_sb3.merl.distill.heading_loss`); on a box of values per agent the
same, with :func:`~erl_sb3.merl.distill.box_loss`.

``merl.variation=ssne`` (the default) adds nothing to SSNE; a config may name a class of its own as
``package.module:Class``.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import TYPE_CHECKING

import torch

from erl_sb3.dqn.td import compiles
from erl_sb3.merl.distill import DistillConfig, distill, greedy_actions
from erl_sb3.td3.policies import per_value
from erl_sb3.utils.imports import make_plugin, plugin_choices

if TYPE_CHECKING:
    from erl_sb3.merl.config import MERLConfig
    from erl_sb3.merl.protocol import MERLRun as MERL


class Variation(abc.ABC):
    """How the critic changes children after SSNE made them.

    ``vary`` gets SSNE's ``children`` (n, D) and, row for row, their parents (the first and second
    tournament winners, (n, D) each, with their selection fitness (n,)), and returns the n
    children that join the population. It runs only on generations where ``merl.model`` (the
    critic) has trained; like a learner its attributes go into checkpoints as data, so keep them
    small, in plain values and tensors.
    """

    #: Whether it works on a model of continuous actions (MultiHeadTD3) too; the built-ins do (they read
    #: the learner's ``greedy_actions`` and ``action_values``).
    continuous: bool = False

    @abc.abstractmethod
    def vary(
        self,
        merl: MERL,
        children: torch.Tensor,
        first: torch.Tensor,
        second: torch.Tensor,
        first_fitness: torch.Tensor,
        second_fitness: torch.Tensor,
    ) -> torch.Tensor:
        """The (n, D) children that replace ``children``."""


def sample_states(merl: MERL) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, obs_dim) stored observations and (B, N) alive flags from the learner's replay buffer."""
    data = merl.model.replay_buffer.sample(merl.distillation.batch)
    return data.observations.to(merl.device), data.alive.to(merl.device).bool()


def fit(
    merl: MERL, start: torch.Tensor, obs: torch.Tensor, target: torch.Tensor, alive: torch.Tensor
) -> torch.Tensor:
    """``start`` distilled towards ``target`` with the run's settings, within ``ea.weight_limit``;
    ``merl.distill_compile=auto`` compiles once the critic has taken ``COMPILE_AFTER`` TD steps, as
    ``dqn.compile=auto`` does (its first compile costs a process seconds, a short run never pays)."""
    cfg = merl.distillation
    cfg = dataclasses.replace(cfg, compile=compiles(cfg.compile, merl.model))
    out = distill(merl.evaluator, start, obs, target, alive, cfg)
    return out.clamp(-merl.ea.weight_limit, merl.ea.weight_limit)


def towards_critic(merl: MERL, vectors: torch.Tensor) -> torch.Tensor:
    """``vectors`` (n, D) distilled towards the critic's greedy actions on stored states."""
    obs, alive = sample_states(merl)
    target = merl.model.greedy_actions(obs).expand(len(vectors), -1, -1)
    return fit(merl, vectors, obs, target, alive)


def fitter_parent(
    first: torch.Tensor, second: torch.Tensor, first_fitness: torch.Tensor, second_fitness: torch.Tensor
) -> torch.Tensor:
    """(n, D) row for row the fitter of two parents (the first on a tie)."""
    return torch.where((second_fitness > first_fitness)[:, None].to(first.device), second, first)


class QFilteredCrossover(Variation):
    """PDERL's Q-filtered distillation crossover (see the module docstring)."""

    continuous = True

    def vary(self, merl, children, first, second, first_fitness, second_fitness):
        obs, alive = sample_states(merl)
        actions = greedy_actions(merl.evaluator, torch.cat([first, second]), obs).view(
            2, len(first), len(obs), -1
        )  # (2, n, B, N * width)
        q_first, q_second = (merl.model.action_values(obs, a) for a in actions)  # (n, B, N) each
        target = torch.where(per_value(q_second > q_first, actions.shape[-1]), actions[1], actions[0])
        return fit(merl, fitter_parent(first, second, first_fitness, second_fitness), obs, target, alive)


class CriticSteps(Variation):
    """CEM-RL-style critic steps on SSNE children (see the module docstring)."""

    continuous = True

    def vary(self, merl, children, first, second, first_fitness, second_fitness):
        return towards_critic(merl, children)


class ArchiveCriticSteps(Variation):
    """PGA-MAP-Elites' policy-gradient operator on archive elites (see the module docstring)."""

    needs_archive = True
    continuous = True

    def vary(self, merl, children, first, second, first_fitness, second_fitness):
        assert merl.archive is not None  # check_archive_use refuses the variation without one
        elites, _ = merl.archive.sample(len(children), merl.generator)
        return towards_critic(merl, elites.to(merl.device))


#: The variations a config names by a short name, with what each does.
VARIATIONS: dict[str, tuple[type[Variation] | None, str]] = {
    "ssne": (None, "SSNE crossover and mutation only"),
    "qfilter": (QFilteredCrossover, "PDERL's Q-filtered distillation crossover"),
    "critic": (CriticSteps, "children distilled towards the critic's greedy actions (CEM-RL)"),
    "pga": (
        ArchiveCriticSteps,
        "archive elites distilled towards the critic's greedy actions (PGA-MAP-Elites)",
    ),
}

VariationSpec = str | Variation | type[Variation] | None


def variation_choices() -> str:
    """The valid values of ``merl.variation``, for error messages."""
    return plugin_choices(VARIATIONS, Variation)


def make_variation(spec: VariationSpec) -> Variation | None:
    """A variation from a name in :data:`VARIATIONS`, ``module:Class``, a class or an instance;
    None (or ``ssne``) for SSNE alone."""
    return make_plugin(spec, VARIATIONS, Variation, "merl.variation")


def check_archive_use(variation: Variation | None, config: MERLConfig, archive_share: float) -> None:
    """What draws from the MAP-Elites archive needs one: a variation with ``needs_archive``, and
    restarts from its elites (``merl.rl_restart_from=archive``)."""
    users = []
    if getattr(variation, "needs_archive", False):
        users.append(f"merl.variation={type(variation).__name__} draws its parents")
    if config.rl_restart_from == "archive":
        users.append("merl.rl_restart_from=archive draws its restarts")
    if users and not archive_share > 0:
        raise ValueError(
            f"{' and '.join(users)} from the MAP-Elites archive: set ea.archive_share > 0 (it is {archive_share!r})"
        )


def distill_config(config: MERLConfig) -> DistillConfig:
    """The distillation settings of a :class:`~erl_sb3.merl.config.MERLConfig`."""
    return DistillConfig(
        steps=config.distill_steps,
        lr=config.distill_lr,
        margin=config.distill_margin,
        batch=config.distill_batch,
        compile=config.distill_compile,
    )


def offspring_improvement(merl: MERL, pairs: int = 200, seed: int = 0) -> dict[str, dict[str, float]]:
    """Each operator's offspring against the better of its two parents, on the same parents.

    ``pairs`` parent pairs are drawn by the EA's tournaments from ``merl``'s evaluated population;
    each pair gets one child per operator: ``mutation`` (the fitter parent, mutated), ``ssne``
    (crossover, then mutation), ``qfilter`` (Q-filtered distillation crossover), ``critic`` (the
    SSNE child distilled towards the critic) and ``critic_parent`` (the fitter parent distilled
    towards the critic, as ``rl_learner=distill`` migrates). Children and parents are evaluated
    together on one episode draw. Returns per operator the share of children whose selection
    fitness beats the fitter parent's (``improved``), at least equals it (``not_worse``), and the
    mean difference (``mean_delta``). Uses its own generator: ``merl``'s run is left as it was,
    but for the replay buffer's sampling.
    """
    from erl_sb3.ea.operators import crossover, mutate, selection_fitness, tournament_select

    gen = torch.Generator().manual_seed(seed)
    pop, ea = merl.population, merl.ea
    if bool(merl.scores[:, 0].isnan().any()):
        raise ValueError(
            "offspring_improvement needs an evaluated population: call merl.evaluate_population() first"
        )
    fitness = selection_fitness(merl.scores, ea)
    first = tournament_select(fitness, pairs, ea.tournament_size, gen)
    second = tournament_select(fitness, pairs, ea.tournament_size, gen)
    a, b = pop[first.to(pop.device)], pop[second.to(pop.device)]
    fa, fb = fitness[first], fitness[second]
    fitter = fitter_parent(a, b, fa, fb)
    ssne = mutate(crossover(a, b, merl.rows, gen), ea, gen)
    children = {
        "mutation": mutate(fitter, ea, gen),
        "ssne": ssne,
        "qfilter": QFilteredCrossover().vary(merl, ssne, a, b, fa, fb),
        "critic": CriticSteps().vary(merl, ssne, a, b, fa, fb),
        "critic_parent": towards_critic(merl, fitter),
    }
    batch = torch.cat([fitter, *children.values()])
    episodes = merl.evaluator.draw(ea.episodes, gen)
    scores = merl.evaluator.evaluate(batch, ea.episodes, gen, start=episodes).scores
    judged = selection_fitness(scores, ea).view(len(children) + 1, pairs)
    out = {}
    for i, name in enumerate(children, start=1):
        delta = judged[i] - judged[0]
        out[name] = {
            "improved": round(float((delta > 0).float().mean()), 3),
            "not_worse": round(float((delta >= 0).float().mean()), 3),
            "mean_delta": round(float(delta.mean()), 3),
        }
    return out
