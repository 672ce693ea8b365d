"""Run files: writes that never leave a half-written file (temp file in the same folder, fsync,
rename), and the per-generation ``metrics.csv``."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np


@contextmanager
def atomic_open(path: str | Path) -> Iterator[BinaryIO]:
    """A binary file to write that appears at ``path`` only once the block ends without error:
    readers see the old file or the new one, never a part (temp file in the same folder, fsync,
    rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class RunLockedError(FileExistsError):
    """Another live process is writing this run directory."""


@contextmanager
def run_lock(directory: str | Path) -> Iterator[None]:
    """Hold ``directory/.lock`` while the block runs, so that two processes never write one run. It
    is an ``flock``: the kernel drops it when its process dies, so a dead writer's lock is simply
    taken over. A second writer gets :class:`RunLockedError` naming the holder's pid."""
    import fcntl

    path = Path(directory) / ".lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "unknown"
            raise RunLockedError(
                f"{directory} is being written by another process (pid {holder}): wait for it or stop it"
            ) from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (``atomic_open``)."""
    with atomic_open(path) as f:
        f.write(data)
    return Path(path)


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend (files only, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def atomic_save_figure(fig: Any, path: str | Path) -> Path:
    """Write a matplotlib figure as PNG atomically, then close it."""
    try:
        with atomic_open(path) as f:
            fig.savefig(f, format="png")
    finally:
        if getattr(fig.canvas, "manager", None) is not None:  # a pyplot figure; others need no closing
            pyplot().close(fig)
    return Path(path)


def read_metrics(path: str | Path) -> list[dict[str, str]]:
    """The rows of a run's ``metrics.csv``."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def best_so_far(rows: list[dict[str, str]]) -> np.ndarray:
    """The best G reached up to each generation (the ``best_fitness`` column's running maximum):
    what the report plots and tables and what a tuning trial scores, whatever a row itself holds."""
    return np.maximum.accumulate(np.array([float(r["best_fitness"]) for r in rows]))


def fitness_at_steps(rows: list[dict[str, str]], steps: float) -> float:
    """The best G a run reached within ``steps`` env steps (the best-so-far G of its last row at or
    below that cost); a run that ended before it keeps its final value (it spent less); NaN when its
    first generation already cost more."""
    return g_within(rows, "env_steps", steps)


def fitness_at_seconds(rows: list[dict[str, str]], seconds: float) -> float:
    """The best G a run reached within ``seconds`` of wall time, as :func:`fitness_at_steps` counts."""
    return g_within(rows, "wall_time", seconds)


def rows_within(rows: list[dict[str, str]], column: str, budget: float) -> int:
    """How many rows (from the first) have a cumulative ``column`` of at most ``budget``."""
    return int(np.searchsorted(np.array([float(r[column]) for r in rows]), budget, side="right"))


def g_within(rows: list[dict[str, str]], column: str, budget: float) -> float:
    """The best-so-far G of the last row whose cumulative ``column`` is at most ``budget``."""
    i = rows_within(rows, column, budget)
    return float(best_so_far(rows)[i - 1]) if i > 0 else float("nan")


def eval_within(rows: list[dict[str, str]], column: str, budget: float) -> float:
    """The ``eval_score`` of the last row whose cumulative ``column`` is at most ``budget``: the
    evaluated return of the policy a run had then, not the best so far (NaN where none)."""
    i = rows_within(rows, column, budget)
    return float(rows[i - 1].get("eval_score") or "nan") if i > 0 else float("nan")


def steps_to_reach(rows: list[dict[str, str]], g: float, column: str = "env_steps") -> float:
    """The env steps (or another cumulative ``column``: ``wall_time``) at which a run's best G
    first reached ``g`` (inf if it never did)."""
    reached = best_so_far(rows) >= g
    return float(rows[int(reached.argmax())][column]) if reached.any() else float("inf")


#: The train keys that end a run before its generations are done (:func:`budget_spent`).
STOPS = ("max_seconds", "stop_at_fitness")


def budget_spent(
    wall_time: float, best_g: float, max_seconds: float | None = None, stop_at_fitness: float | None = None
) -> str | None:
    """The stop a run with this wall time (resumed parts included) and best G has reached:
    ``"max_seconds"`` (its wall-time budget), ``"stop_at_fitness"`` (its goal) or None. The one rule that
    stops a run (``StopAtBudget``), makes its resume a no-op and marks an experiment cell done."""
    if max_seconds is not None and wall_time >= max_seconds:
        return "max_seconds"
    if stop_at_fitness is not None and best_g >= stop_at_fitness:
        return "stop_at_fitness"
    return None


CURVE_SCORES = {
    "final": lambda curve: curve[-1],  # the best G reached
    "mean": lambda curve: curve.mean(),  # the normalized area under the learning curve
}


def curve_score(curve: np.ndarray, objective: str = "final") -> float:
    """One number for a best-so-far curve: ``CURVE_SCORES[objective]`` (``final``: its last value,
    the best G reached; ``mean``: its mean over the generations)."""
    if objective not in CURVE_SCORES:
        raise ValueError(f"objective={objective!r} is invalid: choose from {list(CURVE_SCORES)}")
    return float(CURVE_SCORES[objective](curve))


class MetricsCSV:
    """Per-generation metrics, one row per generation, flushed as written.

    On resume the rows of generations at or after ``keep_before`` (work that the checkpoint does not
    hold) are dropped first, so the file matches an uninterrupted run.
    """

    def __init__(self, path: str | Path, fields: list[str], keep_before: int | None = None) -> None:
        self.path = Path(path)
        self.fields = fields
        rows: list[dict[str, str]] = []
        if keep_before is not None and self.path.exists():
            rows = [r for r in read_metrics(self.path) if int(r["generation"]) < keep_before]
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_bytes(self.path, text.getvalue().encode())

    def write(self, row: Mapping[str, Any], logger: Any = None) -> None:
        """Append ``row`` (opened and closed per row: nothing is held open when a run stops); with an
        SB3 ``logger``, also record it as ``merl/<key>`` with the run's env steps as the step (cost,
        not generations, is what methods are compared at)."""
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.fields).writerow(row)
        if logger is not None:
            for key, value in row.items():
                if key != "env_steps":
                    logger.record(f"merl/{key}", value)
            logger.dump(step=int(row["env_steps"]))
