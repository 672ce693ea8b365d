"""Hand-built parameter vectors: policies that home on given points, for benchmarks that must run
every step, for tests, for the EA's hold-position control (``ea.hold_position``) and for its
random-plan start (``ea.init=homing``)."""

from __future__ import annotations

import torch

from erl_sb3.dqn.multihead_dqn import MultiHeadDQN
from erl_sb3.sim.core import action_directions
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
        raise HomingError("homing_vector needs equal trunk widths >= 4 * n_agents, and no trunk for a switch")
    return layers


def homing_vector(
    model: MultiHeadDQN, target: torch.Tensor, switch: dict[int, tuple[int, torch.Tensor]] | None = None
) -> torch.Tensor:
    """A hand-built parameter vector whose greedy policy walks each agent towards ``target[i]``
    (N, 2; in observation units) and then circles there, so every episode lasts the whole horizon.

    Head i scores action a by move_a . (target_i - pos_i), which is linear in the agent's position.
    A trunk passes each position through as ReLU pairs (x = relu(x) - relu(-x)); with no trunk
    (``net_arch=[]``) the heads read the observation directly, and ``switch = {i: (k, second)}``
    moves agent i's target to ``second`` once task flag k is observed set (another linear term).
    """
    q = model.q_net
    n = len(q.heads)
    layers = _trunk_layers(q, switch)
    # (column of the head's input, sign) that carries coordinate d of agent i.
    columns = (
        (lambda i, d: [(4 * i + 2 * d, 1.0), (4 * i + 2 * d + 1, -1.0)])
        if layers
        else (lambda i, d: [(3 * i + d, 1.0)])
    )
    with torch.no_grad():
        for p in q.parameters():
            p.zero_()
        if layers:
            width = layers[0].out_features
            for i in range(n):
                for d in range(2):
                    for col, sign in columns(i, d):
                        layers[0].weight[col, 3 * i + d] = sign
            for layer in layers[1:]:
                layer.weight.copy_(torch.eye(width))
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
    return model.parameters_to_vector()


def random_homing(model: MultiHeadDQN, k: int, radius: float, generator: torch.Generator) -> torch.Tensor:
    """(k, D) random plans in the network's own terms: in each, every agent homes on its own point
    drawn uniformly from the disc of ``radius`` (observation units) around the base. The points
    know nothing of the tasks; the EA moves them (the biases) and grows the other weights."""
    n = len(model.q_net.heads)
    r = radius * torch.rand(k, n, generator=generator).sqrt()
    angle = 2 * torch.pi * torch.rand(k, n, generator=generator)
    points = torch.stack([r * angle.cos(), r * angle.sin()], -1)
    return torch.stack([homing_vector(model, p) for p in points])
