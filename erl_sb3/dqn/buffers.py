"""Replay buffer with per-agent rewards, per-agent dones and alive masks."""

from __future__ import annotations

import mmap
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize

#: Arrays from this many bytes on are mapped by :func:`lazy_zeros`; smaller ones are np.zeros.
LAZY_FROM = 2**21


def lazy_zeros(shape: tuple[int, ...], dtype: Any) -> np.ndarray:
    """``np.zeros(shape, dtype)`` without NumPy's huge-page advice. NumPy asks the kernel to back
    large arrays with huge pages (``madvise``); where transparent huge pages compact memory on such
    a fault (``defrag`` ``madvise``, these VMs' setting) and free huge pages have run out, each
    first write to the array stalls: a 10^6-row buffer's rows took 1.4-4.4 s to fill once, over a
    run's first generations, against 0.03 s a 64 MiB array without the advice. Large arrays are
    therefore a private anonymous map, which the kernel zero-fills page by page as it is first
    written; where the platform has no such map (Windows), plain ``np.zeros``."""
    size = int(np.prod(shape)) * np.dtype(dtype).itemsize
    if size < LAZY_FROM or not hasattr(mmap, "MAP_ANONYMOUS"):
        return np.zeros(shape, dtype)
    memory = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    return np.frombuffer(memory, dtype=dtype).reshape(shape)


class MultiAgentReplayBufferSamples(NamedTuple):
    observations: th.Tensor  # (B, obs_dim)
    actions: th.Tensor  # (B, N) long, or float: a Box's scaled actions
    next_observations: th.Tensor  # (B, obs_dim)
    dones: th.Tensor  # (B, N) float: agent i's value stops at s' (it died, or the episode ended)
    rewards: th.Tensor  # (B, N) float
    alive: th.Tensor  # (B, N) float: agent i was alive at s (its head learns from this row)
    returns: th.Tensor | None = (
        None  # (B, N) float: agent i's reward summed over the rest of the episode (nan: unknown)
    )


class MultiAgentReplayBuffer(ReplayBuffer):
    """SB3 ``ReplayBuffer`` whose rewards and dones are per agent and which stores alive masks.

    Transitions arrive through ``add`` (SB3's own rollout collection; the per-agent values come
    from ``info["agent_rewards"]``, ``info["alive"]`` and ``info["prev_alive"]``) or through
    :meth:`extend_batch` (the EA's rollouts: one slice write per array). Discrete actions are stored
    as uint8, alive masks and dones as bool, to keep 1e6 paper-scenario transitions near 134 MiB;
    a ``Box`` of one action per agent (headings), or of d values per agent (forces,
    ``action_size=d``), as float32, scaled to [-1, 1] as SB3's off-policy algorithms store theirs.
    Sampling draws from the buffer's own seeded generator, so it is part of the saved state.
    Each row also keeps the per-agent return of the rest of its episode, the Monte-Carlo target
    (:class:`~erl_sb3.dqn.td.StackedTD`): known for the EA's complete episodes, nan for rows
    that arrive one step at a time.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.MultiDiscrete | spaces.Box,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        seed: int | None = None,
        action_size: int | None = None,
    ) -> None:
        if optimize_memory_usage:
            raise ValueError("MultiAgentReplayBuffer does not support optimize_memory_usage=True")
        super().__init__(
            buffer_size, observation_space, action_space, device, n_envs, False, handle_timeout_termination
        )
        width, action_dtype = _joint_actions(action_space)
        n = _agents(width, action_size, action_space)
        shape = (self.buffer_size, self.n_envs)
        # Replace the parent's scalar-reward arrays (np.zeros pages were never touched).
        self.observations = lazy_zeros((*shape, *self.obs_shape), np.float32)
        self.next_observations = lazy_zeros((*shape, *self.obs_shape), np.float32)
        self.actions = lazy_zeros((*shape, width), action_dtype)
        self.rewards = lazy_zeros((*shape, n), np.float32)
        self.dones = lazy_zeros((*shape, n), bool)
        self.alive = lazy_zeros((*shape, n), bool)
        self.returns = lazy_zeros((*shape, n), np.float32)
        # Time-outs are folded into the per-agent dones when a transition is written.
        self.timeouts = np.zeros((0, self.n_envs), dtype=bool)
        self.rng = np.random.default_rng(seed)

    _ROWS = ("observations", "next_observations", "actions", "rewards", "dones", "alive", "returns")

    def __getstate__(self) -> dict[str, Any]:
        """Pickle only the filled rows, so saving a fresh 1e6 buffer does not write 134 MiB of zeros."""
        state = self.__dict__.copy()
        if not self.full:
            for key in self._ROWS:
                state[key] = state[key][: self.pos]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        size = state["buffer_size"]
        for key in self._ROWS:
            if key not in state:  # a buffer pickled before returns were kept
                state[key] = _unknown_returns(state["rewards"])
            rows = state[key]
            if len(rows) < size:
                full = lazy_zeros((size, *rows.shape[1:]), rows.dtype)
                full[: len(rows)] = rows
                state[key] = full
        self.__dict__.update(state)

    def state_dict(self) -> dict[str, Any]:
        """The buffer as tensors and plain values (its filled rows, write position and sampling
        generator), for a checkpoint that loads with ``torch.load(weights_only=True)``."""
        rows = self.buffer_size if self.full else self.pos
        return {
            "rows": {key: th.from_numpy(getattr(self, key)[:rows]) for key in self._ROWS},
            "pos": self.pos,
            "full": self.full,
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`state_dict`'s ``state``; rows of another shape, type or number than
        this buffer holds are a ValueError."""
        for key in self._ROWS:
            saved = state["rows"].get(key)  # a checkpoint from before returns were kept has none
            rows = _unknown_returns(state["rows"]["rewards"].numpy()) if saved is None else saved.numpy()
            into = getattr(self, key)
            if rows.shape[1:] != into.shape[1:] or rows.dtype != into.dtype or len(rows) > self.buffer_size:
                raise ValueError(
                    f"replay buffer {key}: the checkpoint has {rows.dtype} rows of shape {rows.shape}, "
                    f"this buffer holds {into.dtype} rows of shape {into.shape}"
                )
            into[: len(rows)] = rows
        self.pos, self.full = int(state["pos"]), bool(state["full"])
        self.rng.bit_generator.state = state["rng"]

    @property
    def n_transitions(self) -> int:
        """Transitions held (rows times envs)."""
        return self.size() * self.n_envs

    @property
    def nbytes(self) -> int:
        """Bytes held by the stored arrays."""
        arrays = (
            self.observations,
            self.next_observations,
            self.actions,
            self.rewards,
            self.dones,
            self.alive,
            self.returns,
        )
        return sum(a.nbytes for a in arrays)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """One transition per env, as SB3's ``collect_rollouts`` gives them."""
        rewards = np.stack([info["agent_rewards"] for info in infos])
        alive_next = np.stack([info["alive"] for info in infos])
        prev_alive = np.stack([info["prev_alive"] for info in infos])
        timeouts = np.array([info.get("TimeLimit.truncated", False) for info in infos])
        ended = np.asarray(done, dtype=bool) & ~(timeouts & self.handle_timeout_termination)
        # Agent i's value stops when it dies, or when the episode ends for a reason other than time.
        dones = ~alive_next | ended[:, None]
        self._write(
            slice(self.pos, self.pos + 1), obs[None], next_obs[None], action.reshape(1, self.n_envs, -1),
            rewards[None], dones[None], prev_alive[None], _unknown_returns(rewards[None]),
        )  # fmt: skip

    def extend_batch(
        self,
        observations: np.ndarray | th.Tensor,
        actions: np.ndarray | th.Tensor,
        next_observations: np.ndarray | th.Tensor,
        rewards: np.ndarray | th.Tensor,
        dones: np.ndarray | th.Tensor,
        alive: np.ndarray | th.Tensor,
        returns: np.ndarray | th.Tensor | None = None,
    ) -> None:
        """Write T transitions at once (leading dim T, a multiple of ``n_envs``) with one slice write
        per array (two where the ring wraps around); when T exceeds the capacity, the newest stay.
        ``returns`` (T, N), the rest of each episode's reward per agent, is nan where not given."""
        if returns is None:
            returns = _unknown_returns(_numpy(rewards))
        arrays = [
            _numpy(x) for x in (observations, next_observations, actions, rewards, dones, alive, returns)
        ]
        t = arrays[0].shape[0]
        if t % self.n_envs:
            raise ValueError(f"extend_batch needs a multiple of n_envs={self.n_envs} transitions, got {t}")
        rows = t // self.n_envs
        arrays = [a.reshape(rows, self.n_envs, *a.shape[1:]) for a in arrays]
        if rows > self.buffer_size:
            arrays = [a[-self.buffer_size :] for a in arrays]
            self.pos = (self.pos + rows - self.buffer_size) % self.buffer_size
            self.full = True
            rows = self.buffer_size
        first = min(rows, self.buffer_size - self.pos)
        self._write(slice(self.pos, self.pos + first), *(a[:first] for a in arrays))
        if first < rows:
            self._write(slice(0, rows - first), *(a[first:] for a in arrays))

    def _write(self, rows: slice, obs, next_obs, actions, rewards, dones, alive, returns) -> None:
        self.observations[rows] = obs
        self.next_observations[rows] = next_obs
        self.actions[rows] = actions
        self.rewards[rows] = rewards
        self.dones[rows] = dones
        self.alive[rows] = alive
        self.returns[rows] = returns
        self.pos = rows.stop
        if self.pos == self.buffer_size:
            self.full = True
            self.pos = 0

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> MultiAgentReplayBufferSamples:
        return self._gather(*self._draw(batch_size), env=env)

    def sample_steps(
        self, steps: int, batch_size: int, env: VecNormalize | None = None
    ) -> MultiAgentReplayBufferSamples:
        """``steps`` batches at once, each field (steps, batch_size, ...): the rows that ``steps``
        calls of :meth:`sample` would draw, in order, gathered and converted in one go."""
        draws = [self._draw(batch_size) for _ in range(steps)]
        rows, envs = (np.concatenate(d) for d in zip(*draws, strict=True))
        data = self._gather(rows, envs, env=env)
        return MultiAgentReplayBufferSamples(*(x.view(steps, batch_size, *x.shape[1:]) for x in data))

    def _draw(self, batch_size: int) -> tuple[np.ndarray, np.ndarray]:
        upper = self.buffer_size if self.full else self.pos
        if upper == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return self.rng.integers(0, upper, size=batch_size), self.rng.integers(
            0, self.n_envs, size=batch_size
        )

    def _gather(
        self, batch_inds: np.ndarray, env_inds: np.ndarray, env: VecNormalize | None = None
    ) -> MultiAgentReplayBufferSamples:
        flat = batch_inds * self.n_envs + env_inds  # np.take on (rows * envs, ...) views: the fast gather

        def rows(array: np.ndarray) -> np.ndarray:
            return np.take(array.reshape(-1, *array.shape[2:]), flat, axis=0)

        data = (
            self._normalize_obs(rows(self.observations), env),
            rows(self.actions).astype(np.float32 if self.actions.dtype.kind == "f" else np.int64),
            self._normalize_obs(rows(self.next_observations), env),
            rows(self.dones).astype(np.float32),
            self._normalize_reward(rows(self.rewards), env),
            rows(self.alive).astype(np.float32),
            rows(self.returns),
        )
        return MultiAgentReplayBufferSamples(*(self.to_torch(d, copy=False) for d in data))  # fresh arrays


def _agents(width: int, action_size: int | None, action_space: spaces.Space) -> int:
    """The agents of a joint action of ``width`` values, ``action_size`` (None: 1) each."""
    if action_size is None:
        return width
    if (
        isinstance(action_size, bool)
        or not isinstance(action_size, int)
        or action_size < 1
        or width % action_size
    ):
        raise ValueError(
            f"action_size={action_size!r} is invalid for {action_space}: expected an integer >= 1 that divides "
            f"its {width} values"
        )
    return width // action_size


def _joint_actions(action_space: spaces.Space) -> tuple[int, Any]:
    """(values, stored dtype) of a joint action space: ``MultiDiscrete`` as uint8 (int64 beyond
    256 actions), a ``Box`` (headings, or d values per agent) as float32."""
    if isinstance(action_space, spaces.MultiDiscrete):
        return len(action_space.nvec), np.uint8 if action_space.nvec.max() <= 256 else np.int64
    if isinstance(action_space, spaces.Box) and len(action_space.shape) == 1:
        return action_space.shape[0], np.float32
    raise ValueError(
        f"MultiAgentReplayBuffer needs a MultiDiscrete or a one-dimensional Box action space, got {action_space}"
    )


def _unknown_returns(rewards: np.ndarray) -> np.ndarray:
    """Returns for rows whose episode's rest is not known: nan, shaped as their rewards."""
    return np.full(rewards.shape, np.nan, dtype=np.float32)


def _numpy(x: np.ndarray | th.Tensor) -> np.ndarray:
    return x.detach().cpu().numpy() if isinstance(x, th.Tensor) else np.asarray(x)
