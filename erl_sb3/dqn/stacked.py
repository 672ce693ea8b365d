"""A :class:`MultiHeadQNetwork` run with stacked flat parameter vectors: k networks of one shape
in one pass, each ``nn.Linear`` a batched ``baddbmm``, linear heads fused into one product.

The EA evaluates its population through it, the margin-loss distillation fits networks through it,
and :meth:`MultiHeadDQN.train` takes its TD steps through it (:mod:`erl_sb3.dqn.td`): one forward
for every use, with autograd through the vectors where they require it.
"""

from __future__ import annotations

import torch
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn

from erl_sb3.dqn.policies import Dueling, Heading

#: Per-layer stacked parameters: a (k, in, out) weight and (k, 1, out) bias, or a parameter-free module.
Layers = tuple[list, list]


class StackedQ:
    """The forward pass of ``q_net``'s shape on a population of flat vectors (k, D), in the order
    of ``q_net.parameters()`` (:meth:`MultiHeadDQN.parameters_to_vector`)."""

    def __init__(self, q_net: nn.Module) -> None:
        self.net = q_net
        self.names = [n for n, _ in q_net.named_parameters()]
        self.shapes = [p.shape for p in q_net.parameters()]
        self.sizes = [p.numel() for p in q_net.parameters()]
        self.dim = sum(self.sizes)
        # Linear heads (optionally followed by a fixed Heading or Dueling layer) fuse into one product.
        self.fused_heads = all(
            isinstance(h[0], nn.Linear)
            and (len(h) == 1 or (len(h) == 2 and isinstance(h[1], Heading | Dueling)))
            for h in q_net.heads
        )
        if not isinstance(q_net.features_extractor, FlattenExtractor):
            raise TypeError(
                f"stacked forward passes read flat observations, not {type(q_net.features_extractor).__name__}"
            )
        for module in [*q_net.trunk, *(m for h in q_net.heads for m in h)]:
            if list(module.children()) or (list(module.parameters()) and not isinstance(module, nn.Linear)):
                raise TypeError(f"stacked forward passes support Linear layers and activations, not {module}")
        # Where each entry of a flat vector goes in the layout that layers() views: every Linear's
        # weight transposed to (in, out), then its bias; N linear heads side by side as one layer.
        trunk, heads = self._layers_by_copying(torch.arange(self.dim, dtype=torch.float64)[None])
        self.spec = [trunk, *heads]  # the trunk's layers, then each head's (or the fused heads')
        self.layout = torch.cat(
            [t.reshape(-1) for part in self.spec for layer in part if isinstance(layer, tuple) for t in layer]
        ).long()
        #: Fused heads only: (out, A) the fixed linear map of the layers after the heads' product
        #: (Heading, Dueling, or none: the identity), found by running them on the identity; and
        #: the same up to a constant (:meth:`q_values`' ``up_to_a_constant``).
        self.head_map = self.head_map_up_to_a_constant = None
        if self.fused_heads:
            out, post = self.spec[1][0][0].shape[2] // len(q_net.heads), self.spec[1][1:]
            eye = torch.eye(out, device=next(q_net.parameters()).device)
            with torch.no_grad():
                self.head_map = self._apply(post, eye)
                self.head_map_up_to_a_constant = self._apply(post, eye, up_to_a_constant=True)

    def unflatten(self, pop: torch.Tensor) -> dict[str, torch.Tensor]:
        """Stacked parameters ``{name: (k, *shape)}`` from the (k, D) population."""
        if pop.dim() != 2 or pop.shape[1] != self.dim:
            raise ValueError(f"population has shape {tuple(pop.shape)}, expected (k, {self.dim})")
        chunks = torch.split(pop, self.sizes, dim=1)
        return {n: c.reshape(len(pop), *s) for n, c, s in zip(self.names, chunks, self.shapes, strict=True)}

    def _layers_by_copying(self, pop: torch.Tensor) -> Layers:
        """The stacked (k, in, out) weights and (k, 1, out) biases, cut, transposed and joined from
        the flat vectors (run once, on indices, to find :attr:`layout`)."""
        params = self.unflatten(pop)

        def layers(prefix: str, modules: nn.Sequential) -> list:
            out = []
            for i, m in enumerate(modules):
                if isinstance(m, nn.Linear):
                    w, b = params[f"{prefix}.{i}.weight"], params[f"{prefix}.{i}.bias"]
                    out.append((w.transpose(1, 2), b.unsqueeze(1)))
                else:
                    out.append(m)
            return out

        trunk = layers("trunk", self.net.trunk)
        heads = [layers(f"heads.{j}", h) for j, h in enumerate(self.net.heads)]
        # N linear heads -> one (k, hidden, N * out) product, then any Heading or Dueling.
        if self.fused_heads:
            fused = (torch.cat([h[0][0] for h in heads], 2), torch.cat([h[0][1] for h in heads], 2))
            heads = [[fused, *heads[0][1:]]]
        return trunk, heads

    def to_layout(self, pop: torch.Tensor) -> torch.Tensor:
        """(k, D) flat vectors in the order :meth:`from_layout` views."""
        if pop.dim() != 2 or pop.shape[1] != self.dim:
            raise ValueError(f"population has shape {tuple(pop.shape)}, expected (k, {self.dim})")
        return pop[:, self.layout.to(pop.device)]

    def from_layout(self, pop: torch.Tensor) -> Layers:
        """The per-layer stacked weights and biases of vectors in layout order (k, D), as views."""
        k, offset, out = len(pop), 0, []
        for part in self.spec:
            layers = []
            for layer in part:
                if isinstance(layer, tuple):
                    (_, n_in, n_out), b_size = layer[0].shape, layer[1].numel()
                    w = pop[:, offset : offset + n_in * n_out].view(k, n_in, n_out)
                    b = pop[:, offset + n_in * n_out : offset + n_in * n_out + b_size].view(k, 1, n_out)
                    layers.append((w, b))
                    offset += n_in * n_out + b_size
                else:
                    layers.append(layer)
            out.append(layers)
        return out[0], out[1:]

    def layers(self, pop: torch.Tensor) -> Layers:
        """Per-layer stacked (k, in, out) weights and (k, 1, out) biases, ready for ``baddbmm``."""
        return self.from_layout(self.to_layout(pop))

    @staticmethod
    def _apply(layers: list, x: torch.Tensor, up_to_a_constant: bool = False) -> torch.Tensor:
        for layer in layers:
            if isinstance(layer, tuple):
                x = torch.baddbmm(layer[1], x, layer[0])
            else:
                x = (
                    layer.up_to_a_constant(x)
                    if up_to_a_constant and hasattr(layer, "up_to_a_constant")
                    else layer(x)
                )
        return x

    def q_values(self, layers: Layers, obs: torch.Tensor, up_to_a_constant: bool = False) -> torch.Tensor:
        """(k, B, N, A) Q-values of every network on its own observations (k, B, obs_dim). With
        ``up_to_a_constant`` each state's values may be shifted by a constant of that state: the
        dueling and heading heads' state value is left out, for what does not see it (greedy
        actions, a loss on differences between actions) and need not pay for it."""
        trunk, heads = layers
        k, b = obs.shape[:2]
        n = len(self.net.heads)
        if self.net.decentralized:  # each agent's own observation, one trunk
            latent = self._apply(trunk, obs.reshape(k, b * n, -1)).view(k, b, n, -1)
            if self.fused_heads:  # head i on agent i's latent: one product per (network, agent)
                (w, bias), *rest = heads[0]
                w = w.view(k, w.shape[1], n, -1)
                out = torch.einsum("kbnl,klno->kbno", latent, w) + bias.view(k, 1, n, -1)
                return self._apply(rest, out, up_to_a_constant)
            return torch.stack(
                [self._apply(h, latent[:, :, i], up_to_a_constant) for i, h in enumerate(heads)], dim=2
            )
        latent = self._apply(trunk, obs)
        if self.fused_heads:
            fused, *rest = heads[0]
            fused_out = self._apply([fused], latent).view(k, b, n, -1)
            return self._apply(rest, fused_out, up_to_a_constant)
        return torch.stack([self._apply(h, latent, up_to_a_constant) for h in heads], dim=2)
