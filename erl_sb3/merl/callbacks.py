"""Callbacks for :meth:`MERL.learn`, in the style of SB3's ``BaseCallback``.

``on_generation_end(merl, row)`` runs after every generation with its metrics row; returning
``False`` stops training after that generation (``on_training_end`` still runs). The run
directory's writers (metrics and TensorBoard, checkpoints and the best policy) and the stop on
SIGINT/SIGTERM are callbacks like any other, so the loop itself knows none of them.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from stable_baselines3.common.logger import HParam, HumanOutputFormat, Logger, TensorBoardOutputFormat
from tqdm import tqdm

from erl_sb3.config import check_integer
from erl_sb3.merl.checkpoint import CHECKPOINT
from erl_sb3.runs import draw_policy, save_policy
from erl_sb3.utils.io import MetricsCSV, budget_spent
from erl_sb3.utils.signals import StopSignals

if TYPE_CHECKING:
    import torch

    from erl_sb3.merl.protocol import MERLRun as MERL


#: The columns of a run's ``metrics.csv``, one row per generation.
METRICS = [
    "generation", "best_fitness", "mean_fitness", "median_fitness", "rl_fitness", "rl_fate", "champion_tasks",
    "champion_alive", "dqn_loss", "buffer_size", "env_steps", "generation_seconds", "wall_time",
]  # fmt: skip


def metrics_columns(
    champion: Sequence[str] = ("tasks", "alive"), evaluated: bool = False, restarts: bool = False
) -> list[str]:
    """``metrics.csv``'s columns on a domain whose champion's scores are ``champion`` (MOP-BS's:
    :data:`METRICS`), with ``eval_score`` where the best policy is evaluated every generation and
    ``restarts`` (the population's restarts so far) where the EA restarts (``ea.restart_after``)."""
    head, tail = METRICS[: METRICS.index("champion_tasks")], METRICS[METRICS.index("champion_alive") + 1 :]
    return [*head, *(f"champion_{n}" for n in champion), *tail, *(["eval_score"] if evaluated else []),
            *(["restarts"] if restarts else [])]  # fmt: skip


def champion_columns(domain: Any, scores: torch.Tensor) -> dict[str, float]:
    """The ``champion_<name>`` columns of a row from a champion's scores (M,), in the domain's
    ``score_names``, for its ``champion_scores``."""
    return {f"champion_{n}": float(scores[domain.score_names.index(n)]) for n in domain.champion_scores}


class MERLCallback:
    """Base class: override any of the three hooks."""

    def on_training_start(self, merl: MERL) -> None:
        """Before the first generation of a ``learn`` call."""

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool | None:
        """After each generation; ``False`` stops training."""
        return True

    def on_training_end(self, merl: MERL) -> None:
        """After the last generation of a ``learn`` call, or the one a callback stopped at."""


class CallbackList(MERLCallback):
    """Several callbacks in order. Every one sees every generation; training stops if any says so.
    Also accepts None, one callback, or a plain function ``fn(merl, row) -> bool | None``."""

    def __init__(
        self, callbacks: MERLCallback | Callable | Iterable[MERLCallback | Callable] | None = None
    ) -> None:
        if callbacks is None:
            callbacks = []
        elif isinstance(callbacks, MERLCallback) or callable(callbacks):
            callbacks = [callbacks]
        self.callbacks = [c if isinstance(c, MERLCallback) else FunctionCallback(c) for c in callbacks]

    def on_training_start(self, merl: MERL) -> None:
        for c in self.callbacks:
            c.on_training_start(merl)

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        go_on = True
        for c in self.callbacks:
            go_on = c.on_generation_end(merl, row) is not False and go_on
        return go_on

    def on_training_end(self, merl: MERL) -> None:
        for c in self.callbacks:
            c.on_training_end(merl)


class FunctionCallback(MERLCallback):
    """A plain function ``fn(merl, row) -> bool | None`` as a callback."""

    def __init__(self, fn: Callable[[MERL, dict[str, float]], bool | None]) -> None:
        self.fn = fn

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool | None:
        return self.fn(merl, row)


class MetricsCallback(MERLCallback):
    """Appends each row to ``run_dir/metrics.csv`` and logs it to TensorBoard (``run_dir/tb``) through
    the model's SB3 logger as ``merl/<column>``, with the run's env steps as the step; ``hparams``
    (e.g. the run's flattened config) go to TensorBoard's HPARAMS tab. On resume the rows past the
    checkpoint are dropped first, so the file matches an uninterrupted run."""

    def __init__(self, run_dir: str | Path, hparams: Mapping[str, Any] | None = None) -> None:
        self.run_dir = Path(run_dir)
        self.hparams = dict(hparams or {})

    def on_training_start(self, merl: MERL) -> None:
        columns = metrics_columns(
            merl.domain.champion_scores, merl.eval_episodes > 0, merl.ea.restart_after > 0
        )
        self.metrics = MetricsCSV(self.run_dir / "metrics.csv", columns, keep_before=merl.num_generations)
        merl.model.set_logger(Logger(str(self.run_dir), [TensorBoardOutputFormat(str(self.run_dir / "tb"))]))
        if self.hparams and merl.num_generations == 0:
            # TensorBoard's hparams take numbers, strings and bools; anything else as its text.
            values = {
                k: v if isinstance(v, int | float | str | bool) else str(v) for k, v in self.hparams.items()
            }
            merl.model.logger.record(
                "hparams", HParam(values, {"merl/best_fitness": 0.0}), exclude=("stdout", "csv")
            )
            merl.model.logger.dump(step=0)

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        self.metrics.write(row, merl.model.logger)
        return True

    def on_training_end(self, merl: MERL) -> None:
        merl.model.logger.close()


class _TqdmStream:
    """A text stream that writes around any tqdm bar, so tables and bars do not garble each other."""

    def __init__(self, file: TextIO) -> None:
        self.file = file

    def write(self, text: str) -> None:
        tqdm.write(text.rstrip("\n"), file=self.file)

    def flush(self) -> None:
        self.file.flush()


class LogTableCallback(MERLCallback):
    """Every ``log_interval`` generations, and after the last one, SB3's log table of the
    generation's row (``merl/*``) and counters (``time/*``), through an SB3 ``Logger`` with
    ``formats`` (default: stdout; SB3's ``HumanOutputFormat`` objects, or "stdout")."""

    def __init__(self, log_interval: int = 1, formats: list[Any] | None = None) -> None:
        self.log_interval = check_integer("log_interval", log_interval, 1)
        outputs = formats or ["stdout"]
        self.logger = Logger(
            None, [HumanOutputFormat(_TqdmStream(sys.stdout)) if f == "stdout" else f for f in outputs]
        )
        self.last: dict[str, float] | None = None

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        self.last = row
        if merl.num_generations % self.log_interval == 0:
            self._dump(merl, row)
        return True

    def on_training_end(self, merl: MERL) -> None:
        if self.last is not None and merl.num_generations % self.log_interval != 0:
            self._dump(merl, self.last)  # a run shorter than log_interval still ends with its table
        self.last = None

    def _dump(self, merl: MERL, row: dict[str, float]) -> None:
        for key in ("best_fitness", "mean_fitness", "median_fitness", "rl_fitness", "rl_fate", "dqn_loss"):
            self.logger.record(f"merl/{key}", row[key])
        self.logger.record("merl/best_ever", float(merl.best_scores[0]))
        self.logger.record("time/generations", merl.num_generations)
        self.logger.record("time/env_steps", merl.env_steps)
        self.logger.record("time/generation_seconds", row["generation_seconds"])
        self.logger.record("time/wall_seconds", row["wall_time"])
        self.logger.dump(step=merl.env_steps)


class ProgressBarCallback(MERLCallback):
    """A tqdm bar over the generations on a terminal; where stderr is not one (a batch log), a
    plain line every ``plain_every`` generations instead of a bar's ``\\r`` updates."""

    def __init__(self, total: int, plain_every: int = 10, file: TextIO | None = None) -> None:
        self.total, self.plain_every, self.file = total, max(1, plain_every), file or sys.stderr
        self.bar: tqdm | None = None

    def on_training_start(self, merl: MERL) -> None:
        if self.file.isatty():
            self.bar = tqdm(
                total=self.total, initial=merl.num_generations, desc="MERL", unit="gen", file=self.file
            )

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        best = float(merl.best_scores[0])
        if self.bar is not None:
            self.bar.update()
            self.bar.set_postfix(best=f"{best:.2f}", rl=f"{row['rl_fitness']:.2f}")
        elif merl.num_generations % self.plain_every == 0 or merl.num_generations == self.total:
            print(f"generation {merl.num_generations}/{self.total}: best {merl.domain.score_names[0]} {best:.2f}, "
                  f"env steps {merl.env_steps}, {row['wall_time']:.1f} s", file=self.file, flush=True)  # fmt: skip
        return True

    def on_training_end(self, merl: MERL) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


#: What a run that ended (not one stopped by a signal) keeps of its checkpoint (``checkpoint=``).
CHECKPOINT_POLICIES = {
    "keep": "all of it: the run can go on exactly",
    "light": "all but the replay buffer (most of its size): it can go on, its learner's data restarts",
    "delete": "nothing: metrics.csv and best_policy.zip stay",
}


class CheckpointCallback(MERLCallback):
    """``merl.save(run_dir)`` every ``every`` generations; at the end the best policy as
    ``best_policy.zip``, a picture of one of its episodes (``trajectory.png``), and the checkpoint
    that ``at_end`` (:data:`CHECKPOINT_POLICIES`) keeps. A run that ``stop`` (a
    :class:`StopOnSignal`) stopped keeps all of it, to go on exactly."""

    def __init__(
        self,
        run_dir: str | Path,
        every: int = 10,
        seed: int = 0,
        at_end: str = "keep",
        stop: StopOnSignal | None = None,
        verbose: bool = True,
    ) -> None:
        if at_end not in CHECKPOINT_POLICIES:
            raise ValueError(f"checkpoint={at_end!r} is invalid: choose from {list(CHECKPOINT_POLICIES)}")
        self.run_dir, self.every, self.seed, self.verbose = Path(run_dir), every, seed, verbose
        self.at_end, self.stop = at_end, stop
        self.saved_at: int | None = None

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        if merl.num_generations % self.every == 0:
            merl.save(self.run_dir)
            self.saved_at = merl.num_generations
        return True

    def on_training_end(self, merl: MERL) -> None:
        save_policy(merl.best_policy(), self.run_dir / "best_policy.zip")
        g = draw_policy(merl.evaluator, merl.best_vector, self.run_dir / "trajectory.png", self.seed)
        # Last, so that a crash before it still leaves a checkpoint to go on from.
        stopped = self.stop is not None and self.stop.signal is not None
        policy = "keep" if stopped else self.at_end
        if policy == "delete":
            (self.run_dir / CHECKPOINT).unlink(missing_ok=True)
        elif policy == "light" or self.saved_at != merl.num_generations:
            merl.save(self.run_dir, replay_buffer=policy == "keep")
        if self.verbose:
            best = float(merl.best_scores[0])
            name = merl.domain.score_names[0]
            tqdm.write(
                f"best {name} {best:.2f} (drawn episode: {name} {g:.4g}); run directory: {self.run_dir}"
            )


class StopAtBudget(MERLCallback):
    """Stops a run after the generation at which its wall time (a resumed run's earlier parts
    included) reaches ``max_seconds`` or its best fitness (MOP-BS: G; the best member ever)
    reaches ``stop_at_fitness`` (``stop_at_g``, its old name, still works); the run ends as after
    a signal, with its checkpoint and best policy written, and a resume with a larger budget goes
    on exactly. ``stopped`` names the stop reached (:func:`budget_spent`)."""

    def __init__(
        self,
        max_seconds: float | None = None,
        stop_at_fitness: float | None = None,
        stop_at_g: float | None = None,
    ) -> None:
        self.max_seconds = max_seconds
        self.stop_at_fitness = stop_at_fitness if stop_at_fitness is not None else stop_at_g
        self.stopped: str | None = None

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        self.stopped = budget_spent(
            merl.wall_time, float(merl.best_scores[0]), self.max_seconds, self.stop_at_fitness
        )
        return self.stopped is None


class StopOnSignal(MERLCallback):
    """SIGINT/SIGTERM stop training after the current generation (so its checkpoint is written);
    a second signal stops at once (:class:`~erl_sb3.utils.signals.StopSignals`). Call
    :meth:`restore` when done, also after an error, to put the previous handlers back."""

    def __init__(self) -> None:
        self._signals = StopSignals(raise_on_second=True)

    @property
    def signal(self) -> int | None:
        """The signal that asked to stop, or None."""
        return self._signals.signal

    def on_training_start(self, merl: MERL) -> None:
        self._signals.install()

    def on_generation_end(self, merl: MERL, row: dict[str, float]) -> bool:
        return self.signal is None

    def on_training_end(self, merl: MERL) -> None:
        self.restore()

    def restore(self) -> None:
        self._signals.restore()
