"""Distillation with a margin loss: fit population-shaped networks to target actions on stored states.

Champions' greedy actions sit on knife-edges (25-60% of agent-steps have a top-2 action-value gap
below 1% of the spread), so a plain TD or cross-entropy step is not a small behaviour change. The
loss here is DQfD's large-margin loss on action values normalized by each state's spread,

    L = max_a (q(s, a) + m [a != a*]) - q(s, a*),    q = Q / (max_a Q - min_a Q),

which is zero once the target action a* leads by the margin m (a share of the spread), and the
step is a trust region relative to each network's own scale: w = w0 + rms(w0) z, with Adam on z.
Every network of a batch is fitted at once through the evaluator's stacked forward pass.
"""

from __future__ import annotations

import dataclasses

import torch

from erl_sb3.ea.evaluation import PopulationEvaluator


@dataclasses.dataclass(frozen=True)
class DistillConfig:
    """How far and how hard a distillation moves a network: the config keys ``merl.distill_*``,
    whose defaults are :class:`erl_sb3.merl.config.MERLConfig`'s."""

    steps: int  # Adam steps
    lr: float  # step size, as a share of each network's RMS weight
    margin: float  # the target action's required lead, as a share of the state's Q spread
    batch: int  # stored states the targets are set on


def margin_loss(q: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, margin: float) -> torch.Tensor:
    """(k,) the mean large-margin loss of action values ``q`` (k, B, N, A) for the target actions
    ``target`` (k, B, N) over the (B, N) or (k, B, N) entries where ``mask`` holds."""
    spread = (q.amax(-1, keepdim=True) - q.amin(-1, keepdim=True)).detach().clamp_min(1e-8)
    q = q / spread
    off_target = torch.ones_like(q).scatter_(-1, target.unsqueeze(-1), 0.0)
    per_entry = (q + margin * off_target).amax(-1) - q.gather(-1, target.unsqueeze(-1)).squeeze(-1)
    mask = mask.expand_as(per_entry).float()
    return (per_entry * mask).sum((1, 2)) / mask.sum((1, 2)).clamp_min(1.0)


def greedy_actions(evaluator: PopulationEvaluator, pop: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
    """(k, B, N) each network's greedy actions on the shared states ``obs`` (B, obs_dim)."""
    with torch.no_grad():
        layers = evaluator.q.layers(pop)
        return evaluator.q.q_values(layers, obs.expand(len(pop), -1, -1)).argmax(-1)


def distill(
    evaluator: PopulationEvaluator,
    start: torch.Tensor,
    obs: torch.Tensor,
    target: torch.Tensor,
    mask: torch.Tensor,
    cfg: DistillConfig,
) -> torch.Tensor:
    """(k, D) the networks ``start`` (k, D) after ``cfg.steps`` margin-loss steps towards the
    target actions ``target`` (k, B, N) on the states ``obs`` (B, obs_dim), where ``mask`` (B, N)
    holds (the agents that were alive)."""
    start = start.detach()
    scale = start.pow(2).mean(1, keepdim=True).sqrt().clamp_min(1e-8)
    z = torch.zeros_like(start, requires_grad=True)
    optimizer = torch.optim.Adam([z], lr=cfg.lr)
    states = obs.expand(len(start), -1, -1)
    for _ in range(cfg.steps):
        # The loss sees only differences between a state's action values: its gradient sums to
        # zero over the actions, so the dueling state value and mean advantage can be left out.
        q = evaluator.q.q_values(evaluator.q.layers(start + scale * z), states, up_to_a_constant=True)
        loss = margin_loss(q, target, mask, cfg.margin).sum()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return (start + scale * z).detach()
