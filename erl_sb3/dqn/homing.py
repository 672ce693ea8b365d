"""Hand-built parameter vectors: policies that home on given points, for benchmarks that must run
every step, for tests, for the EA's hold-position control (``ea.hold_position``) and for its
random-plan start (``ea.init=homing``)."""

from __future__ import annotations

import torch

from erl_sb3.dqn.multihead_dqn import MultiHeadDQN
from erl_sb3.sim.core import action_directions
from erl_sb3.sim.scenario import Scenario
from erl_sb3.utils.errors import ReportedError


class HomingError(ReportedError, ValueError):
    """The network cannot hold a homing policy (its heads are MLPs, or its trunk cannot pass the
    positions through): bad input, exit status 2 on the command line."""


def _trunk_layers(q: torch.nn.Module, switch: dict | None) -> list[torch.nn.Linear]:
    """The trunk's linear layers, where :func:`homing_vector` can build on them: linear heads, and
    a trunk (if any) of equal widths >= 4 * n_agents without a switch."""
    layers = [m for m in q.trunk if isinstance(m, torch.nn.Linear)]
    if len(q.heads[0]) != 1 + (q.heading or q.dueling):
        raise HomingError("homing_vector needs linear heads")
    width = layers[0].out_features if layers else 0
    if layers and (switch or width < 4 * len(q.heads) or any(m.out_features != width for m in layers)):
        raise HomingError(
            "homing_vector needs equal trunk widths >= 4 * n_agents, and no trunk for a switch or a followed point"
        )
    return layers


def homing_vector(
    model: MultiHeadDQN,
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
    q = model.q_net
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
    s, n, k = scenario, scenario.n_agents, scenario.n_tasks
    start = 3 * n + k * s.obs_task_flags
    tasks = [start + 2 * j for j in range(k)] if s.obs_task_positions else []
    start += 2 * k * s.obs_task_positions
    return tasks + ([start + 2 * j for j in range(n)] if s.obs_nearest_task else [])


def random_homing(
    model: MultiHeadDQN, k: int, radius: float, generator: torch.Generator, points: list[int] | None = None
) -> torch.Tensor:
    """(k, D) random plans in the network's own terms: in each, every agent homes on its own point
    drawn uniformly from the disc of ``radius`` (observation units) around the base. Where the
    observation holds ``points`` (:func:`observed_points`), each agent instead follows, with
    probability 1/2, a random fraction in [0, 1] of a random one of them (a task, a nearest open
    task: its own or a teammate's), where the heads read the observation directly (no trunk: a
    trunk passes only the positions through). None of this reads where the tasks are; the EA moves
    the points and fractions and grows the other weights."""
    n = len(model.q_net.heads)
    if any(isinstance(m, torch.nn.Linear) for m in model.q_net.trunk):
        points = None
    r = radius * torch.rand(k, n, generator=generator).sqrt()
    angle = 2 * torch.pi * torch.rand(k, n, generator=generator)
    targets = torch.stack([r * angle.cos(), r * angle.sin()], -1)
    if not points:
        return torch.stack([homing_vector(model, t) for t in targets])
    follows = torch.rand(k, n, generator=generator) < 0.5
    which = torch.randint(len(points), (k, n), generator=generator)
    share = torch.rand(k, n, generator=generator)
    vectors = []
    for m in range(k):
        follow = {i: (points[int(which[m, i])], float(share[m, i])) for i in range(n) if follows[m, i]}
        vectors.append(homing_vector(model, torch.where(follows[m, :, None], 0.0, targets[m]), follow=follow))
    return torch.stack(vectors)
