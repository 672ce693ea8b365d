"""SSNE-style evolutionary operators over a population of flat parameter vectors (k, D).

After the SSNE operators of the original ERL/MERL code, vectorized over the whole population:
row-wise crossover (each row of a weight matrix, and each bias entry, comes from one parent) and
per-weight Gaussian mutation scaled by ``|w|``, with rare super-mutations and resets. Every draw comes
from the ``generator`` passed in, so a run is reproducible and resumable.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from typing import NamedTuple

import torch
from torch import nn

from erl_sb3.ea.archive import EliteArchive

#: A hook that rewrites children: (children, first parents, second parents, first fitness,
#: second fitness) -> children, all row for row.
Vary = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


@dataclasses.dataclass(frozen=True)
class EAConfig:
    """Settings of the EA (config group ``ea``)."""

    population_size: int = 10
    episodes: int = 1
    elites: int = 1
    tournament_size: int = 3
    crossover: str = "rows"  # what a child takes from one parent: rows (SSNE) or heads (whole agents)
    crossover_prob: float = 1.0
    archive_share: float = 0.0  # children whose second parent is a MAP-Elites archive elite (0: no archive)
    mutation_prob: float = 0.9
    mutation_frac: float = 0.1
    mutation_strength: float = 0.1
    super_mutation_prob: float = 0.05
    super_mutation_strength: float = 10.0
    reset_prob: float = 0.05
    weight_limit: float = 1e6
    epsilon: float = 0.0  # per-agent random-action probability in the members' rollouts
    reach_bonus: float = 0.0
    reevaluate: bool = False
    init: str = "default"  # the initial population: default (PyTorch's layer init) or homing (random plans)
    hold_position: int = 0  # initial members that hold position at the base (a control: G = n_agents at once)
    restart_after: int = 0  # generations without a rise in the best G before a restart (0: never)
    evaluator: str = "local"  # local: one batched simulation; ray: sharded over Ray actors
    actors: int = 2  # evaluator=ray: the actors (one CPU and one simulator each)

    def __post_init__(self) -> None:
        def bad(key: str, valid: str) -> None:
            raise ValueError(f"ea.{key}={getattr(self, key)!r} is invalid: {valid}")

        if self.population_size < 2:
            bad("population_size", "must be >= 2")
        if self.episodes < 1:
            bad("episodes", "must be >= 1")
        if not 0 <= self.elites < self.population_size:
            bad("elites", f"must be in [0, population_size={self.population_size})")
        if self.tournament_size < 1:
            bad("tournament_size", "must be >= 1")
        if self.init not in ("default", "homing"):
            bad("init", "must be 'default' (PyTorch's layer init) or 'homing' (agents home on random points)")
        if self.crossover not in ("rows", "heads"):
            bad(
                "crossover", "must be 'rows' (each weight row from one parent) or 'heads' (each agent's head)"
            )
        if self.evaluator not in ("local", "ray"):
            bad("evaluator", "must be 'local' (one batched simulation) or 'ray' (sharded over Ray actors)")
        if self.actors < 1:
            bad("actors", "must be >= 1")
        if self.restart_after < 0:
            bad("restart_after", "must be >= 0 (generations without a gain before a restart; 0: never)")
        if not 0 <= self.hold_position <= self.population_size:
            bad("hold_position", f"must be in [0, population_size={self.population_size}]")
        for key in (
            "crossover_prob",
            "archive_share",
            "mutation_prob",
            "mutation_frac",
            "super_mutation_prob",
            "reset_prob",
            "epsilon",
        ):
            if not 0.0 <= getattr(self, key) <= 1.0:
                bad(key, "must be a probability in [0, 1]")
        if not 0.0 <= self.reach_bonus < 1.0:
            bad("reach_bonus", "must be in [0, 1), so that it only breaks ties between equal G")
        if self.super_mutation_prob + self.reset_prob > 1.0:
            bad("reset_prob", "super_mutation_prob + reset_prob must be <= 1")


def row_ids(module: nn.Module, unit: str = "rows") -> torch.Tensor:
    """(D,) for every entry of the flat parameter vector, the id of the crossover unit it belongs
    to: a row of a matrix (dim >= 2, rows along dim 0) or a single entry of a vector (bias); with
    ``unit="heads"`` every parameter of agent head ``heads.<i>`` shares one id, so a child takes
    each agent's whole policy from one parent (the trunk's rows still cross one by one)."""
    ids, offset, heads = [], 0, {}
    for name, p in module.named_parameters():
        head = re.match(r"heads\.(\d+)\.", name) if unit == "heads" else None
        if head is not None:
            if head.group(1) not in heads:
                heads[head.group(1)] = offset
                offset += 1
            ids.append(torch.full((p.numel(),), heads[head.group(1)]))
            continue
        if p.dim() >= 2:
            rows = p.shape[0]
            ids.append(torch.arange(rows).repeat_interleave(p[0].numel()) + offset)
        else:
            rows = p.numel()
            ids.append(torch.arange(rows) + offset)
        offset += rows
    return torch.cat(ids)


def tournament_select(fitness: torch.Tensor, n: int, size: int, generator: torch.Generator) -> torch.Tensor:
    """(n,) indices: each the fittest of ``size`` members drawn uniformly with replacement (ties go
    to the first drawn)."""
    contenders = torch.randint(len(fitness), (n, size), generator=generator)
    return contenders.gather(1, fitness[contenders].argmax(1, keepdim=True)).squeeze(1)


def crossover(
    a: torch.Tensor, b: torch.Tensor, rows: torch.Tensor, generator: torch.Generator
) -> torch.Tensor:
    """Children (n, D): each crossover row from parent ``a`` or ``b`` with probability 1/2."""
    n_rows = int(rows.max()) + 1
    from_b = torch.rand(a.shape[0], n_rows, generator=generator) < 0.5
    return torch.where(from_b[:, rows.to(from_b.device)].to(a.device), b, a)


def mutate(pop: torch.Tensor, cfg: EAConfig, generator: torch.Generator) -> torch.Tensor:
    """Mutated copy of ``pop`` (n, D). A member is mutated with ``mutation_prob``; then each weight
    with ``mutation_frac``: ``w += N(0, (strength |w|)^2)``, a super-mutation with strength
    ``super_mutation_strength`` (probability ``super_mutation_prob``) or a reset to N(0, 1)
    (``reset_prob``); finally weights are clipped to +-``weight_limit``."""
    cpu = pop.detach().cpu()
    shape = cpu.shape
    member = torch.rand(shape[0], 1, generator=generator) < cfg.mutation_prob
    touched = (torch.rand(shape, generator=generator) < cfg.mutation_frac) & member
    kind = torch.rand(shape, generator=generator)
    noise = torch.randn(shape, generator=generator)
    super_ = kind < cfg.super_mutation_prob
    reset = (kind >= cfg.super_mutation_prob) & (kind < cfg.super_mutation_prob + cfg.reset_prob)
    strength = torch.where(super_, cfg.super_mutation_strength, cfg.mutation_strength)
    mutated = torch.where(reset, noise, cpu + noise * strength * cpu.abs())
    out = torch.where(touched, mutated, cpu).clamp(-cfg.weight_limit, cfg.weight_limit)
    return out.to(pop.device)


def breed(
    pop: torch.Tensor,
    fitness: torch.Tensor,
    n: int,
    cfg: EAConfig,
    rows: torch.Tensor,
    generator: torch.Generator,
    vary: Vary | None = None,
    archive: EliteArchive | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(n, D) children and the indices of their population parents: two tournament-selected
    parents each (the second, for ``cfg.archive_share`` of the children, an elite drawn from the
    ``archive`` instead), crossover (with ``crossover_prob``, else a copy of the first parent),
    then mutation, then ``vary`` (children, first parents, second parents, their fitness) if given."""
    if n == 0:
        return pop[:0].clone(), torch.zeros(0, dtype=torch.long)
    first = tournament_select(fitness, n, cfg.tournament_size, generator)
    second = tournament_select(fitness, n, cfg.tournament_size, generator)
    a, b = pop[first.to(pop.device)], pop[second.to(pop.device)]
    fitness_b = fitness[second]
    if archive is not None and len(archive) and cfg.archive_share > 0:
        m = round(cfg.archive_share * n)  # the tournaments drew in random order: a random share
        stones, stone_fitness = archive.sample(m, generator)
        b, fitness_b = torch.cat([stones.to(b), b[m:]]), torch.cat([stone_fitness, fitness_b[m:]])
        second = second[m:]
    crossed = torch.rand(n, 1, generator=generator) < cfg.crossover_prob
    children = mutate(
        torch.where(crossed.to(pop.device), crossover(a, b, rows, generator), a), cfg, generator
    )
    if vary is not None:
        children = vary(children, a, b, fitness[first], fitness_b)
    return children, torch.cat([first, second])


#: The scores' column that ``ea.reach_bonus`` reads: a domain with a reach puts it there (MOP-BS's
#: G, tasks, alive, reach); :func:`erl_sb3.merl.merl.check_domain_use` refuses the bonus elsewhere.
REACH_COLUMN = 3


def selection_fitness(scores: torch.Tensor, cfg: EAConfig) -> torch.Tensor:
    """(k,) what selection ranks: the mean fitness (column 0; MOP-BS: G), plus ``reach_bonus`` times
    the reach (column :data:`REACH_COLUMN`).

    The bonus is below 1, so it never outranks a whole point of G on one episode; it orders members
    of equal G by how far towards the tasks they got while connected, a gradient across the G
    plateaus that G alone lacks. Without a bonus only G is read, so ``scores`` may hold G alone.
    """
    if cfg.reach_bonus == 0.0:
        return scores[:, 0]
    return scores[:, 0] + cfg.reach_bonus * scores[:, REACH_COLUMN]


def elite_indices(fitness: torch.Tensor, n: int) -> torch.Tensor:
    """The ``n`` fittest, best first; ties keep the lower index (stable sort)."""
    return torch.sort(fitness, descending=True, stable=True).indices[:n]


#: What became of a migrant at the selection after it joined, as ERL logs it.
FATES = ("elite", "selected", "discarded")


class NextGeneration(NamedTuple):
    population: torch.Tensor  # (k, D)
    scores: torch.Tensor  # (k, S): NaN rows for the unevaluated children
    fate: str  # of the member at ``judge``: one of FATES, or "" when none was judged
    migrant_index: int | None  # where the migrant of this call sits in ``population`` (rl_slot=child)


def next_generation(
    pop: torch.Tensor,
    scores: torch.Tensor,
    rl_vector: torch.Tensor | None,
    rl_scores: torch.Tensor | None,
    cfg: EAConfig,
    rows: torch.Tensor,
    generator: torch.Generator,
    judge: int | None = None,
    vary: Vary | None = None,
    rl_slot: str = "child",
    archive: EliteArchive | None = None,
) -> NextGeneration:
    """The next population and its known scores, and the fate of an earlier migrant.

    ``scores`` (k, S) holds each evaluated member's scores, G first; selection ranks them by
    :func:`selection_fitness`. The RL copy (if any) either takes a child's slot
    (``rl_slot="child"``: elites + RL copy + children; it meets selection in the next call, where
    its index is passed as ``judge``) or first replaces the worst member, so it competes for elite
    and parent places in this very selection (``"worst"``: it is the one judged). The judged member
    is an ``elite``, else ``selected`` if a tournament picked it as a parent, else ``discarded``.
    ``vary`` rewrites the children and ``archive`` lends second parents as in :func:`breed`.
    """
    k = pop.shape[0]
    if rl_vector is not None and rl_slot == "worst":
        worst = int(selection_fitness(scores, cfg).argmin())
        pop, scores = pop.clone(), scores.clone()
        pop[worst], scores[worst] = rl_vector, rl_scores
        rl_vector, judge = None, worst
    fitness = selection_fitness(scores, cfg)
    elites = elite_indices(fitness, cfg.elites)
    migrants = [] if rl_vector is None else [rl_vector.reshape(1, -1)]
    n_children = k - cfg.elites - len(migrants)
    children, parents = breed(pop, fitness, n_children, cfg, rows, generator, vary, archive)
    new_pop = torch.cat([pop[elites.to(pop.device)], *migrants, children])
    unknown = torch.full((n_children, scores.shape[1]), float("nan"))
    new_scores = torch.cat([scores[elites], *([rl_scores.reshape(1, -1)] if migrants else []), unknown])
    fate = ""
    if judge is not None:
        fate = (
            "elite"
            if bool((elites == judge).any())
            else "selected"
            if bool((parents == judge).any())
            else "discarded"
        )
    return NextGeneration(new_pop, new_scores, fate, cfg.elites if migrants else None)
