"""The kernels' gate and the one kernel that is no domain's: greedy actions (numba).

Whether compiled CPU kernels run (:func:`runs`) is one switch for the whole package:
``ERL_SB3_KERNELS`` (``numba`` or ``torch``) and :func:`use`. The MOP-BS simulator's kernels
(:mod:`erl_sb3.domains.mopbs.kernels`) and the population evaluator's greedy actions both ask it.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import numpy as np
import torch

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; a platform without it runs torch
    numba = None

AVAILABLE = numba is not None

#: ``ERL_SB3_KERNELS``'s values: ``torch`` runs the torch rules everywhere (for a check, or a
#: platform where numba misbehaves); unset or ``numba``, the kernels run where they can.
CHOICES = ("numba", "torch")


def chosen(value: str | None) -> bool:
    """Whether the kernels start on for this value of ``ERL_SB3_KERNELS`` (None: unset)."""
    if value is not None and value not in CHOICES:
        raise ValueError(f"ERL_SB3_KERNELS={value!r} is not one of {', '.join(CHOICES)}")
    return value != "torch"


_enabled = AVAILABLE and chosen(os.environ.get("ERL_SB3_KERNELS"))


@contextlib.contextmanager
def use(enabled: bool) -> Iterator[None]:
    """Run the block with the kernels on (where numba is installed) or off (the torch rules)."""
    global _enabled
    before, _enabled = _enabled, enabled and AVAILABLE
    try:
        yield
    finally:
        _enabled = before


if AVAILABLE:

    @numba.njit(cache=True, nogil=True)
    def _argmax(values, out):
        """out[i] = the first index of row i's largest value (of its first NaN, if any), as torch's max."""
        for i in range(values.shape[0]):
            best = values[i, 0]
            index = 0
            if best == best:
                for j in range(1, values.shape[1]):
                    v = values[i, j]
                    if v != v:
                        index = j
                        break
                    if v > best:
                        best = v
                        index = j
            out[i] = index


def _array(t: torch.Tensor) -> np.ndarray:
    """The NumPy view of a CPU tensor, made contiguous for the kernels' plain loops."""
    return t.contiguous().numpy()


def runs(*tensors: torch.Tensor) -> bool:
    """Whether the kernels take these tensors: they are on (:func:`use`, ``ERL_SB3_KERNELS``), the
    tensors are float32 CPU tensors outside autograd, and no ``torch.compile`` is tracing them (it
    traces the torch rules)."""
    if not _enabled or torch.compiler.is_compiling():
        return False
    for t in tensors:  # noqa: SIM110 - a loop, not all() of a generator: this runs several times a step
        if t.device.type != "cpu" or t.dtype != torch.float32 or t.requires_grad:
            return False
    return True


def argmax(values: torch.Tensor) -> torch.Tensor:
    """The indices (...,) of the largest of each row of ``values`` (..., A), as ``values.max(-1)``."""
    flat = values.reshape(-1, values.shape[-1])
    out = torch.empty(flat.shape[0], dtype=torch.int64)
    _argmax(_array(flat), out.numpy())
    return out.view(values.shape[:-1])
