"""Distillation with a margin loss: fit population-shaped networks to target actions on stored states.

Champions' greedy actions sit on knife-edges (25-60% of agent-steps have a top-2 action-value gap
below 1% of the spread), so a plain TD or cross-entropy step is not a small behaviour change. The
loss here is DQfD's large-margin loss on action values normalized by each state's spread,

    L = max_a (q(s, a) + m [a != a*]) - q(s, a*),    q = Q / (max_a Q - min_a Q),

which is zero once the target action a* leads by the margin m (a share of the spread), and the
step is a trust region relative to each network's own scale: w = w0 + rms(w0) z, with Adam on z.
Every network of a batch is fitted at once through the evaluator's stacked forward pass. On
headings (a :class:`~erl_sb3.td3.policies.MultiHeadActor`) the targets are angles and the loss is
1 - cos of the heading's angle to its target (:func:`heading_loss`), and for a box of values
(VMAS's forces) the squared distance of its scaled actions to the target's (:func:`box_loss`), in
the same trust region.
"""

from __future__ import annotations

import dataclasses
import functools

import torch

from erl_sb3.dqn.stacked import StackedQ
from erl_sb3.ea.evaluation import PopulationEvaluator
from erl_sb3.td3.policies import domain_actions
from erl_sb3.utils.adam import fused_adam_available
from erl_sb3.utils.compiling import CompiledOrPlain


@dataclasses.dataclass(frozen=True)
class DistillConfig:
    """How far and how hard a distillation moves a network: the config keys ``merl.distill_*``,
    whose defaults are :class:`erl_sb3.merl.config.MERLConfig`'s."""

    steps: int  # Adam steps
    lr: float  # step size, as a share of each network's RMS weight
    margin: float  # the target action's required lead, as a share of the state's Q spread
    batch: int  # stored states the targets are set on
    compile: (
        bool | str
    )  # linear heads' written-out step through torch.compile; "auto" is resolved by variation.fit


def margin_loss(q: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, margin: float) -> torch.Tensor:
    """(k,) the mean large-margin loss of action values ``q`` (k, B, N, A) for the target actions
    ``target`` (k, B, N) over the (B, N) or (k, B, N) entries where ``mask`` holds."""
    spread = (q.amax(-1, keepdim=True) - q.amin(-1, keepdim=True)).detach().clamp_min(1e-8)
    q = q / spread
    off_target = torch.ones_like(q).scatter_(-1, target.unsqueeze(-1), 0.0)
    per_entry = (q + margin * off_target).amax(-1) - q.gather(-1, target.unsqueeze(-1)).squeeze(-1)
    return masked_mean(per_entry, mask)


def masked_mean(per_entry: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(k,) the mean of ``per_entry`` (k, B, N) over the entries where ``mask`` (B, N) or (k, B, N) holds."""
    mask = mask.expand_as(per_entry).float()
    return (per_entry * mask).sum((1, 2)) / mask.sum((1, 2)).clamp_min(1.0)


def heading_loss(heading: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(k,) the mean of 1 - cos(angle - target) of an actor's headings ``heading`` (k, B, N, 2)
    against the target angles ``target`` (k, B, N) over the entries where ``mask`` holds: zero
    once each heading points at its target, whatever its length."""
    along = heading[..., 0] * target.cos() + heading[..., 1] * target.sin()
    per_entry = 1.0 - along / heading.norm(dim=-1).clamp_min(1e-8)
    return masked_mean(per_entry, mask)


def box_loss(values: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, bound: float) -> torch.Tensor:
    """(k,) the mean over the entries where ``mask`` (B, N) holds of the squared distance, averaged
    over each agent's d values, between an actor's scaled box actions tanh(``values``) (k, B, N, d)
    and the target actions ``target`` (k, B, N * d) in the domain's units (within +-``bound``)."""
    scaled = target.view(values.shape) / bound
    return masked_mean((torch.tanh(values) - scaled).pow(2).mean(-1), mask)


def greedy_actions(evaluator: PopulationEvaluator, pop: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
    """(k, B, N) each network's greedy actions on the shared states ``obs`` (B, obs_dim): the best
    discrete action, or on a continuous domain each heading's angle, or (k, B, N * d) a box's values."""
    sim = evaluator.sim
    with torch.no_grad():
        layers = evaluator.q.layers(pop)
        out = evaluator.q.q_values(layers, obs.expand(len(pop), -1, -1))
        return domain_actions(out, sim.action_size, sim.action_bound) if sim.continuous else out.argmax(-1)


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
    holds (the agents that were alive). On a continuous domain the targets are angles and the
    loss is :func:`heading_loss`, or a box's values (k, B, N * d) and :func:`box_loss`, in the
    same trust region."""
    start = start.detach()
    scale = start.pow(2).mean(1, keepdim=True).sqrt().clamp_min(1e-8)
    linear_heads = evaluator.q.head_map is not None and not evaluator.q.spec[0]
    continuous = evaluator.sim.continuous
    if linear_heads and not (evaluator.q.net.decentralized or continuous):  # on the whole observation
        return _linear_distill(evaluator.q, start, scale, obs, target, mask, cfg)
    if not continuous:
        loss_of = functools.partial(margin_loss, margin=cfg.margin)
    elif evaluator.sim.action_size is None:
        loss_of = heading_loss
    else:
        loss_of = functools.partial(box_loss, bound=evaluator.sim.action_bound)
    z = torch.zeros_like(start, requires_grad=True)
    optimizer = torch.optim.Adam([z], lr=cfg.lr)
    states = obs.expand(len(start), -1, -1)
    for _ in range(cfg.steps):
        # The loss sees only differences between a state's action values: its gradient sums to
        # zero over the actions, so the dueling state value and mean advantage can be left out.
        q = evaluator.q.q_values(evaluator.q.layers(start + scale * z), states, up_to_a_constant=True)
        loss = loss_of(q, target, mask).sum()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return (start + scale * z).detach()


def _linear_distill(
    q: StackedQ, start: torch.Tensor, scale: torch.Tensor, obs: torch.Tensor, target: torch.Tensor,
    mask: torch.Tensor, cfg: DistillConfig,
) -> torch.Tensor:  # fmt: skip
    """:func:`distill` for linear heads on the observation, its loss's gradient written out
    (:func:`_linear_gradient`, through ``torch.compile`` where ``cfg.compile``). Adam is elementwise,
    so it runs on the stacked layout [W (in, N * out), b (N * out)]. The same steps as autograd's to
    float rounding, in a fraction of the time."""
    k, n, n_actions = len(start), len(q.net.heads), q.head_map_up_to_a_constant.shape[1]
    layout = q.layout.to(start.device)
    start_l = start[:, layout]
    z = torch.zeros_like(start_l, requires_grad=True)
    optimizer = torch.optim.Adam([z], lr=cfg.lr, fused=fused_adam_available(z.device))  # one kernel on (k, D)
    target_t = target.transpose(1, 2).unsqueeze(2)  # (k, N, 1, B)
    not_target = torch.zeros(k, n, n_actions, len(obs), device=obs.device)  # -inf on the target actions
    not_target.scatter_(2, target_t, float("-inf"))
    weight = mask.expand(k, *mask.shape[-2:]).float().transpose(1, 2)  # (k, N, B)
    weight = weight / weight.sum((1, 2), keepdim=True).clamp_min(1.0)
    gradient = _compiled_gradient() if cfg.compile else _linear_gradient
    for _ in range(cfg.steps):
        z.grad = gradient(
            start_l + scale * z.detach(), scale, obs, target_t, not_target, weight, q.head_map_up_to_a_constant,
            cfg.margin,
        )  # fmt: skip
        optimizer.step()
    out_vectors = torch.empty_like(start)
    out_vectors[:, layout] = (start_l + scale * z).detach()
    return out_vectors


def _linear_gradient(
    theta: torch.Tensor, scale: torch.Tensor, obs: torch.Tensor, target_t: torch.Tensor,
    not_target: torch.Tensor, weight: torch.Tensor, p_map: torch.Tensor, margin: float,
) -> torch.Tensor:  # fmt: skip
    """(k, D) the margin loss's gradient in z (theta = start + scale z) for the stacked linear heads
    ``theta`` [W (in, N * out), b (N * out)] and their fixed map ``p_map`` (out, A).

    Each network's action values (up to a constant) are linear in the observation, Q = x W_q +
    b_q with W_q = W P; they are computed as (k, N, A, B), so that the reductions over the A actions
    run along contiguous states. The loss's gradient in Q is (1 / spread) on the best other action
    (shared among ties, as autograd shares a maximum's) less that on the target, where the target
    does not lead by the margin. A pure function of its inputs, so that inductor can fuse its
    passes over the (k, N, A, B) values into a few loops."""
    (k, n, n_actions, _), n_obs, out = not_target.shape, obs.shape[1], p_map.shape[0]
    split = n_obs * n * out
    w, b = theta[:, :split].view(k, n_obs, n, out), theta[:, split:].view(k, n, 1, out)
    w_q = (w.transpose(1, 2) @ p_map).transpose(2, 3)  # (k, N, A, in)
    b_q = (b @ p_map).transpose(2, 3)  # (k, N, A, 1)
    values = torch.baddbmm(
        b_q.reshape(k, n * n_actions, 1), w_q.reshape(k, n * n_actions, n_obs), obs.T.expand(k, -1, -1)
    ).view(k, n, n_actions, -1)
    spread = (values.amax(2) - values.amin(2)).clamp_min(1e-8)
    taken = values.gather(2, target_t).squeeze(2)
    others = values.add_(not_target)
    best_other = others.amax(2)
    shortfall = margin + (best_other - taken) / spread  # the loss of each entry, where > 0
    coef = (weight * (shortfall > 0) / spread).unsqueeze(2)
    # 1 on the best other actions, 0 elsewhere (float arithmetic: faster than a comparison).
    is_best = others.sub_(best_other.unsqueeze(2)).sign_().add_(1.0)
    d_values = is_best.mul_(coef / is_best.sum(2, keepdim=True))
    d_values.scatter_(2, target_t, -coef)  # (never a best other: those are -inf there)
    d_w_q = d_values.view(k, n * n_actions, -1) @ obs  # (k, N * A, in)
    d_w = (p_map @ d_w_q.view(k, n, n_actions, n_obs)).permute(0, 3, 1, 2)  # (k, in, N, out)
    d_b = d_values.sum(3) @ p_map.T  # (k, N, out)
    return torch.cat([d_w.reshape(k, -1), d_b.reshape(k, -1)], 1).mul_(scale)


@functools.cache
def _compiled_gradient() -> CompiledOrPlain:
    """:func:`_linear_gradient` through ``torch.compile``, made once per process (it compiles on
    first use, a few seconds, and again for new shapes)."""
    return CompiledOrPlain(_linear_gradient, "distilling without it")
