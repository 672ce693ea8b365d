"""Hand-built parameter vectors: policies that home on given points, for benchmarks that must run
every step, for tests, for the EA's hold-position control (``ea.hold_position``) and for its
random-plan start (``ea.init=homing``)."""

from __future__ import annotations

from typing import NamedTuple

import torch

from erl_sb3.domains.mopbs.core import action_directions
from erl_sb3.domains.mopbs.scenario import Scenario
from erl_sb3.dqn.multihead_dqn import MultiAgentOffPolicy
from erl_sb3.utils.errors import ReportedError


class HomingError(ReportedError, ValueError):
    """The network cannot hold a homing policy (its heads are MLPs, or its trunk cannot pass the
    positions through): bad input, exit status 2 on the command line."""


def _trunk_layers(q: torch.nn.Module, switch: dict | None) -> list[torch.nn.Linear]:
    """The trunk's linear layers, where :func:`homing_vector` can build on them: linear heads, and
    a trunk (if any) of equal widths >= 4 * n_agents without a switch."""
    layers = [m for m in q.trunk if isinstance(m, torch.nn.Linear)]
    head = list(q.heads[0])
    if not isinstance(head[0], torch.nn.Linear) or any(isinstance(m, torch.nn.Linear) for m in head[1:]):
        raise HomingError("homing_vector needs linear heads")
    width = layers[0].out_features if layers else 0
    if layers and (switch or width < 4 * len(q.heads) or any(m.out_features != width for m in layers)):
        raise HomingError(
            "homing_vector needs equal trunk widths >= 4 * n_agents, and no trunk for a switch or a followed point"
        )
    return layers


def homing_vector(
    model: MultiAgentOffPolicy,
    target: torch.Tensor,
    switch: dict[int, tuple[int, torch.Tensor]] | None = None,
    follow: dict[int, tuple[int, float]] | None = None,
) -> torch.Tensor:
    """A hand-built parameter vector whose greedy policy walks each agent towards ``target[i]``
    (N, 2; in observation units) and then circles there, so every episode lasts the whole horizon.

    Head i scores action a by move_a . (target_i - pos_i), which is linear in the agent's position.
    A trunk passes each position through as ReLU pairs (x = relu(x) - relu(-x)); with no trunk
    (``net_arch=[]``) the heads read the observation directly, and ``switch = {i: (k, second)}``
    moves agent i's target to ``second`` once task flag k is observed set (another linear term);
    ``follow = {i: (column, w)}`` adds ``w`` times the observed point whose (x, y) start at that
    column (a task's position, an agent's nearest open task: :func:`observed_points`) to agent
    i's target, so the plan moves with the tasks.
    """
    q = model.population_net
    n = len(q.heads)
    layers = _trunk_layers(q, switch or follow)
    # (column of the head's input, sign) that carries coordinate d of agent i.
    columns = (
        (lambda i, d: [(4 * i + 2 * d, 1.0), (4 * i + 2 * d + 1, -1.0)])
        if layers
        else (lambda i, d: [(3 * i + d, 1.0)])
    )
    with torch.no_grad():
        for p in q.parameters():
            p.zero_()
        _pass_positions(layers, n, columns)
        # What a head outputs for a heading h: the 8 move values, or h itself (heading heads); a
        # dueling head's last output, V, stays 0.
        moves = torch.eye(2) if q.heading else action_directions().float()
        m = len(moves)
        for i, head in enumerate(q.heads):
            lin = head[0]
            for d in range(2):
                for col, sign in columns(i, d):
                    lin.weight[:m, col] = -sign * moves[:, d]
            lin.bias[:m] = moves @ target[i]
            if switch and i in switch:
                flag, second = switch[i]
                lin.weight[:m, 3 * n + flag] = moves @ (torch.as_tensor(second) - target[i])
            if follow and i in follow:
                column, w = follow[i]
                lin.weight[:m, column : column + 2] += w * moves
    return model.parameters_to_vector()


def _pass_positions(layers: list[torch.nn.Linear], n: int, columns) -> None:  # noqa: ANN001
    """Set a trunk (if any) to carry every agent's position through as ReLU pairs."""
    if not layers:
        return
    for i in range(n):
        for d in range(2):
            for col, sign in columns(i, d):
                layers[0].weight[col, 3 * i + d] = sign
    for layer in layers[1:]:
        layer.weight.copy_(torch.eye(layers[0].out_features))


def observed_points(scenario: Scenario) -> list[int]:
    """The first column of each (x, y) point the observation holds besides the agents' own
    positions: the tasks' positions (``obs_task_positions``) and each agent's nearest open task
    (``obs_nearest_task``), relative to the base in observation units, like the targets."""
    s, columns = scenario, scenario.obs_columns
    tasks = [columns["task_positions"] + 2 * j for j in range(s.n_tasks)] if s.obs_task_positions else []
    return tasks + (
        [columns["nearest_task"] + 2 * j for j in range(s.n_agents)] if s.obs_nearest_task else []
    )


class Plans(NamedTuple):
    """k random plans of n agents: each agent's fixed target (k, n, 2; observation units) and the
    observed point it follows (``column`` (k, n), -1 for none) with its fraction ``share`` (k, n)."""

    targets: torch.Tensor
    column: torch.Tensor
    share: torch.Tensor


def random_plans(
    k: int, n: int, radius: float, generator: torch.Generator, points: list[int] | None
) -> Plans:
    """Every agent homes on its own point drawn uniformly from the disc of ``radius`` around the
    base; where the observation holds ``points`` (:func:`observed_points`), each agent instead
    follows, with probability 1/2, a random fraction in [0, 1] of a random one of them (a task, a
    nearest open task: its own or a teammate's). None of this reads where the tasks are."""
    r = radius * torch.rand(k, n, generator=generator).sqrt()
    angle = 2 * torch.pi * torch.rand(k, n, generator=generator)
    targets = torch.stack([r * angle.cos(), r * angle.sin()], -1)
    if not points:
        return Plans(targets, torch.full((k, n), -1), torch.zeros(k, n))
    follows = torch.rand(k, n, generator=generator) < 0.5
    which = torch.randint(len(points), (k, n), generator=generator)
    share = torch.rand(k, n, generator=generator)
    column = torch.where(follows, torch.tensor(points)[which], -1)
    return Plans(torch.where(follows[..., None], 0.0, targets), column, torch.where(follows, share, 0.0))


def plan_vectors(model: MultiAgentOffPolicy, plans: Plans) -> torch.Tensor:
    """(k, D) the parameter vectors :func:`homing_vector` builds for each plan (its targets, and
    ``follow`` where a column is set), all at once: the plans differ only in the heads' biases (the
    targets) and in two weight columns per follower (the followed point)."""
    q = model.population_net
    _trunk_layers(q, bool((plans.column >= 0).any()))  # a followed point needs the heads on the observation
    base = homing_vector(model, torch.zeros(len(q.heads), 2))
    offsets, at = {}, 0
    for p in q.parameters():
        offsets[id(p)], at = at, at + p.numel()
    moves = torch.eye(2) if q.heading else action_directions().float()
    m = len(moves)
    pop = base.expand(len(plans.targets), -1).clone()
    for i, head in enumerate(q.heads):
        lin = head[0]
        pop[:, offsets[id(lin.bias)] + torch.arange(m)] = plans.targets[:, i] @ moves.T
        rows = offsets[id(lin.weight)] + torch.arange(m)[:, None] * lin.in_features  # (m, 1)
        for column in plans.column[:, i].unique().tolist():
            if column >= 0:
                members = (plans.column[:, i] == column).nonzero().squeeze(1)
                slots = (rows + column + torch.arange(2)).flatten()  # weight[:m, column : column + 2]
                pop[members[:, None], slots] = (plans.share[members, i, None, None] * moves).flatten(1)
    return pop


def random_homing(
    model: MultiAgentOffPolicy,
    k: int,
    radius: float,
    generator: torch.Generator,
    points: list[int] | None = None,
) -> torch.Tensor:
    """(k, D) random plans (:func:`random_plans`) in the network's own terms
    (:func:`plan_vectors`); the EA moves the points and fractions and grows the other weights.
    Observed points are followed only where the heads read the observation directly (no trunk: a
    trunk passes only the positions through)."""
    if any(isinstance(m, torch.nn.Linear) for m in model.population_net.trunk):
        points = None
    return plan_vectors(model, random_plans(k, len(model.population_net.heads), radius, generator, points))
