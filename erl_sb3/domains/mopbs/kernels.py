"""Compiled CPU kernels (numba) for the costly parts of a population's step: the moves, tasks and
the link rule, the observation, distances, greedy actions, the reach's closest approach and L1's
spacing.

The simulator (:mod:`erl_sb3.domains.mopbs.core`), the evaluator and the rewards call them where
:func:`runs` says so, and the torch rules everywhere else (a GPU, ``torch.compile``, gradients,
``ERL_SB3_KERNELS=torch``); both give the same bits. The torch rules spend a step in a few dozen
small ops (two distance matrices, a flood fill of batched products that runs one round per hop);
the kernels walk each episode once, the link rule a breadth-first search over its alive agents
that stops once every one is linked.

Distances are computed as torch's CPU ``cdist`` and ``norm`` compute them for two coordinates,
``sqrt(fma(dy, dy, dx * dx))`` in float32, so that every range check at its boundary falls the
same way (``tests/test_kernels.py`` holds the two paths to equal results, boundary cases
included).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import torch

from erl_sb3.domains.mopbs.scenario import Scenario
from erl_sb3.utils.kernels import AVAILABLE, CHOICES, _array, argmax, chosen, runs, use

if AVAILABLE:
    import numba
    from numba import types
    from numba.extending import intrinsic

#: The gate (AVAILABLE, CHOICES, chosen, use, runs) and argmax are erl_sb3.utils.kernels', one switch.
__all__ = ["AVAILABLE", "CHOICES", "argmax", "chosen", "closest_approach", "distances", "move",
           "nearest_other", "observe", "runs", "settle", "squared_range", "use"]  # fmt: skip

if AVAILABLE:

    @intrinsic
    def _fma(typingctx, a, b, c):  # noqa: ARG001 - numba's intrinsic signature
        """a * b + c rounded once (LLVM's fma), as torch's vectorized CPU kernels compute it."""
        sig = types.float32(types.float32, types.float32, types.float32)

        def codegen(context, builder, signature, args):  # noqa: ARG001
            return builder.fma(*args)

        return sig, codegen

    @numba.njit(cache=True, inline="always")
    def _dist2(ax, ay, bx, by):
        """The squared distance whose square root torch's ``cdist`` takes."""
        dx = ax - bx
        dy = ay - by
        return _fma(dy, dy, dx * dx)

    @numba.njit(cache=True, inline="always")
    def _dist(ax, ay, bx, by):
        return np.sqrt(_dist2(ax, ay, bx, by))

    @numba.njit(cache=True, nogil=True)
    def _distances(a, b, out):
        """out[i, p, q] = |a[i, p] - b[i, q]| for (M, P, 2) and (M, Q, 2) points."""
        for i in range(a.shape[0]):
            for p in range(a.shape[1]):
                ax, ay = a[i, p, 0], a[i, p, 1]
                for q in range(b.shape[1]):
                    out[i, p, q] = _dist(ax, ay, b[i, q, 0], b[i, q, 1])

    @numba.njit(cache=True, nogil=True)
    def _settle(pos, alive, done, tasks, base, comm_range, task_radius, out_alive, out_done, queue):
        """Write the step's task flags and link rule for B episodes into ``out_done``, ``out_alive``.
        The ranges come squared (:func:`squared_range`): no square root is taken."""
        n_batch, n_agents = alive.shape
        n_tasks = tasks.shape[1]
        bx, by = base[0], base[1]
        for b in range(n_batch):
            for k in range(n_tasks):
                hit = done[b, k]
                if not hit:
                    tx, ty = tasks[b, k, 0], tasks[b, k, 1]
                    for n in range(n_agents):
                        if alive[b, n] and _dist2(pos[b, n, 0], pos[b, n, 1], tx, ty) <= task_radius:
                            hit = True
                            break
                out_done[b, k] = hit
            # Breadth-first from the base over alive agents: the base's neighbours, then theirs,
            # until every alive agent is linked or the chain ends.
            head = 0
            tail = 0
            unlinked = 0
            for n in range(n_agents):
                linked = alive[b, n] and _dist2(pos[b, n, 0], pos[b, n, 1], bx, by) <= comm_range
                out_alive[b, n] = linked
                if linked:
                    queue[tail] = n
                    tail += 1
                elif alive[b, n]:
                    unlinked += 1
            while head < tail and unlinked > 0:
                i = queue[head]
                head += 1
                ix, iy = pos[b, i, 0], pos[b, i, 1]
                for j in range(n_agents):
                    if (
                        alive[b, j]
                        and not out_alive[b, j]
                        and _dist2(ix, iy, pos[b, j, 0], pos[b, j, 1]) <= comm_range
                    ):
                        out_alive[b, j] = True
                        queue[tail] = j
                        tail += 1
                        unlinked -= 1

    @numba.njit(cache=True, nogil=True)
    def _closest(pos, alive, tasks, closest):
        """closest[b, k] = min(closest[b, k], the distance of episode b's nearest alive agent to task k)."""
        for b in range(pos.shape[0]):
            for k in range(tasks.shape[1]):
                c2 = np.float32(np.inf)
                tx, ty = tasks[b, k, 0], tasks[b, k, 1]
                for n in range(pos.shape[1]):
                    if alive[b, n]:
                        c2 = min(c2, _dist2(pos[b, n, 0], pos[b, n, 1], tx, ty))
                # One square root per task: the root of the least square is the least distance.
                closest[b, k] = min(closest[b, k], np.sqrt(c2))

    # No nan to order (positions are finite) and no signed zero (squares are +0): with just these
    # two of fast-math's liberties the loop's minimum vectorizes (2x), the same bits.
    @numba.njit(cache=True, nogil=True, fastmath={"nnan", "nsz"})
    def _nearest_other(pos, alive, base, out):
        """out[b, n] = the distance from agent n to the nearest other alive agent, or to the base
        when no other agent is alive."""
        inf = np.float32(np.inf)
        for b in range(pos.shape[0]):
            xs, ys, linked = pos[b, :, 0], pos[b, :, 1], alive[b]
            others = 0
            for j in range(pos.shape[1]):
                others += linked[j]
            for n in range(pos.shape[1]):
                px, py = xs[n], ys[n]
                if others - linked[n] == 0:
                    out[b, n] = _dist(px, py, base[0], base[1])
                    continue
                best = inf
                for j in range(pos.shape[1]):
                    d2 = _dist2(px, py, xs[j], ys[j])
                    best = min(best, d2 if linked[j] and j != n else inf)
                # The square root is monotone: the root of the least square is the least distance.
                out[b, n] = np.sqrt(best)

    @numba.njit(cache=True, nogil=True)
    def _move(pos, actions, moves, alive, out_pos):
        """out_pos = pos + moves[actions] for alive agents, pos for the others. Returns the flat
        index of the first action out of range (negative ones count from the end, as in torch), or
        -1 when there is none."""
        n_moves = moves.shape[0]
        for b in range(pos.shape[0]):
            for n in range(pos.shape[1]):
                if alive[b, n]:
                    a = actions[b, n]
                    if a < 0:
                        a += n_moves
                    if a < 0 or a >= n_moves:
                        return b * pos.shape[1] + n
                    out_pos[b, n, 0] = pos[b, n, 0] + moves[a, 0]
                    out_pos[b, n, 1] = pos[b, n, 1] + moves[a, 1]
                else:
                    out_pos[b, n, 0] = pos[b, n, 0]
                    out_pos[b, n, 1] = pos[b, n, 1]
        return -1

    @numba.njit(cache=True, nogil=True)
    def _observe(pos, alive, done, tasks, t, base, scale, horizon, flags, positions, nearest, time, out):
        """Write each episode's observation, in :meth:`MOPBSSimulator.observe`'s layout, into ``out``."""
        n_batch, n_agents = alive.shape
        n_tasks = tasks.shape[1]
        bx, by = base[0], base[1]
        one = np.float32(1.0)
        for b in range(n_batch):
            c = 0
            for n in range(n_agents):
                out[b, c] = (pos[b, n, 0] - bx) / scale
                out[b, c + 1] = (pos[b, n, 1] - by) / scale
                out[b, c + 2] = one if alive[b, n] else np.float32(0.0)
                c += 3
            if flags:
                for k in range(n_tasks):
                    out[b, c] = one if done[b, k] else np.float32(0.0)
                    c += 1
            if positions:
                for k in range(n_tasks):
                    out[b, c] = (tasks[b, k, 0] - bx) / scale
                    out[b, c + 1] = (tasks[b, k, 1] - by) / scale
                    c += 2
            if nearest:
                for n in range(n_agents):
                    best = np.float32(np.inf)
                    nx, ny = bx, by
                    for k in range(n_tasks):
                        if not done[b, k]:
                            # Rooted before comparing: two squares may round to one distance,
                            # and then the first task is the nearest, as in torch's min.
                            d = _dist(pos[b, n, 0], pos[b, n, 1], tasks[b, k, 0], tasks[b, k, 1])
                            if d < best:
                                best = d
                                nx, ny = tasks[b, k, 0], tasks[b, k, 1]
                    out[b, c] = (nx - bx) / scale
                    out[b, c + 1] = (ny - by) / scale
                    c += 2
            if time:
                out[b, c] = one - t[b] / horizon


@functools.lru_cache(maxsize=64)
def squared_range(r: float) -> np.float32:
    """The largest float32 x whose float32 square root is at most float32 ``r``: ``sqrt(d2) <= r``
    exactly when ``d2 <= squared_range(r)``, since a correctly rounded square root is monotone."""
    r32 = np.float32(r)
    if not r32 >= 0:  # a negative (or nan) range links nothing: no square root is <= it
        return np.float32(-1.0)
    x = r32 * r32
    down, up = np.float32(0.0), np.float32(np.inf)
    while np.sqrt(x) > r32:
        x = np.nextafter(x, down)
    while x < up and np.sqrt(np.nextafter(x, up)) <= r32:
        x = np.nextafter(x, up)
    return x


def distances(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., P, Q) distances between (..., P, 2) and (..., Q, 2) points, the bits of torch's ``cdist``;
    the batch dimensions broadcast."""
    batch = torch.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    m = math.prod(batch)
    a = a.expand(*batch, *a.shape[-2:]).reshape(m, *a.shape[-2:])
    b = b.expand(*batch, *b.shape[-2:]).reshape(m, *b.shape[-2:])
    out = torch.empty(a.shape[0], a.shape[1], b.shape[1], dtype=torch.float32)
    _distances(_array(a), _array(b), out.numpy())
    return out.view(*batch, a.shape[1], b.shape[1])


def nearest_other(pos: torch.Tensor, alive: torch.Tensor, base: torch.Tensor) -> torch.Tensor:
    """(B, N) each agent's distance to the nearest other alive agent, or to the base where no
    other agent is alive."""
    out = torch.empty(alive.shape, dtype=torch.float32)
    _nearest_other(_array(pos), _array(alive), base.numpy(), out.numpy())
    return out


def closest_approach(
    pos: torch.Tensor, alive: torch.Tensor, tasks: torch.Tensor, closest: torch.Tensor
) -> None:
    """Lower ``closest`` (B, K), in place, to the distance of each task's nearest alive agent."""
    _closest(_array(pos), _array(alive), _array(tasks), closest.numpy())


def move(pos: torch.Tensor, actions: torch.Tensor, moves: torch.Tensor, alive: torch.Tensor) -> torch.Tensor:
    """(B, N, 2) positions after step 1 (no current): each alive agent moves ``moves[action]``.
    An action out of range raises torch's IndexError, as the torch rule's indexing does."""
    out = torch.empty(pos.shape, dtype=torch.float32)
    actions = actions.long()
    bad = _move(_array(pos), _array(actions), moves.numpy(), _array(alive), out.numpy())
    if bad >= 0:
        value = int(actions.flatten()[bad])
        raise IndexError(f"index {value} is out of bounds for dimension 0 with size {len(moves)}")
    return out


def observe(
    pos: torch.Tensor,
    alive: torch.Tensor,
    done: torch.Tensor,
    tasks: torch.Tensor,
    t: torch.Tensor,
    base: torch.Tensor,
    scenario: Scenario,
) -> torch.Tensor:
    """(B, obs_dim) observations, the kernel's form of :meth:`MOPBSSimulator.observe`; ``t`` is
    (B,) float32, each episode's time."""
    s = scenario
    out = torch.empty(pos.shape[0], s.obs_dim, dtype=torch.float32)
    _observe(
        _array(pos),
        _array(alive),
        _array(done),
        _array(tasks),
        _array(t),
        base.numpy(),
        np.float32(s.obs_scale),
        np.float32(s.horizon),
        s.obs_task_flags,
        s.obs_task_positions,
        s.obs_nearest_task,
        s.obs_time,
        out.numpy(),
    )
    return out


def settle(
    pos: torch.Tensor,
    alive: torch.Tensor,
    done: torch.Tensor,
    tasks: torch.Tensor,
    base: torch.Tensor,
    comm_range: float,
    task_radius: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(alive (B, N), done (B, K)) after a step whose agents stand at ``pos``: the kernel's form of
    steps 2 and 3 of :meth:`MOPBSSimulator.settle <erl_sb3.domains.mopbs.core.MOPBSSimulator.settle>`.

    CPU float32 tensors only. The ranges are compared in float32, as torch compares a float32
    tensor with a Python number.
    """
    n_batch, n_agents = alive.shape
    out_alive = torch.empty((n_batch, n_agents), dtype=torch.bool)
    out_done = torch.empty(done.shape, dtype=torch.bool)
    _settle(
        _array(pos),
        _array(alive),
        _array(done),
        _array(tasks),
        base.numpy(),
        squared_range(comm_range),
        squared_range(task_radius),
        out_alive.numpy(),
        out_done.numpy(),
        np.empty(n_agents, dtype=np.int64),
    )
    return out_alive, out_done
