"""The per-episode limit of a random MOP-BS scenario: ``python -m erl_sb3.bounds scenario=swarm16_random``.

On the held-out episodes an experiment's ``evaluate`` draws (``episodes``, ``seed``), two numbers
per episode:

* an analytic **upper bound**: the robots, plus the tasks that a chain of them can reach and link
  back from within the horizon (a task ``d`` from the base, less ``task_radius``, needs
  ``ceil(d / comm_range)`` robots and ``d / speed`` steps);
* a **clairvoyant lower bound**: the best G of a plan known for that one episode: the better of
  the chains for any N and a search that knows the episode's tasks, run on that one layout for
  ``seconds`` of one core (``search``: train overrides, by default ``learner=plan_restarts``), stopping
  early at the upper bound.

``bounds.csv`` holds one row an episode (with the chains for any N's G beside them), ``summary.md``
their means. Each search is a train run under ``out/search/episode_<i>``: a stopped command
resumes them, a finished one is skipped.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections.abc import Sequence
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import torch
import yaml

from erl_sb3.config import ConfigError, check_integer, compose, config_help, to_yaml
from erl_sb3.domains.mopbs import MOPBSSimulator, Scenario, make_scenario
from erl_sb3.domains.mopbs.scripted import scripted_scores
from erl_sb3.experiment import Cell, run_cell
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.io import atomic_write_bytes, best_so_far, read_metrics

#: ``bounds.csv``'s columns.
COLUMNS = ["episode", "upper_bound", "clairvoyant", "search", "chain", "search_seconds"]


def held_out_tasks(scenario: Scenario, episodes: int, seed: int) -> torch.Tensor:
    """(E, K, 2) the task positions of the ``episodes`` episodes that an evaluation seeded with
    ``seed`` meets (:meth:`PopulationEvaluator.evaluate` draws them so)."""
    if scenario.random_tasks is None:
        raise ConfigError("bounds need a scenario that draws its tasks (random_tasks); this one's are fixed")
    sim = MOPBSSimulator(scenario)
    return sim.draw(episodes, torch.Generator().manual_seed(seed)).tasks.double()


def upper_bound(scenario: Scenario, tasks: torch.Tensor) -> torch.Tensor:
    """(E,) per episode of ``tasks`` (E, K, 2): the robots plus the tasks that a chain of them can
    reach, linked to the base, within the horizon. No plan scores more."""
    d = ((tasks - torch.tensor(scenario.base, dtype=tasks.dtype)).norm(dim=-1) - scenario.task_radius).clamp(
        min=0
    )
    robots = torch.ceil(d / scenario.comm_range).clamp(min=1)
    reachable = (robots <= scenario.n_agents) & (d <= scenario.speed * scenario.horizon)
    return reachable.sum(-1).to(torch.float64) + scenario.n_agents


def search_cell(cfg: dict[str, Any], tasks: torch.Tensor, episode: int, bound: float) -> Cell:
    """The clairvoyant search on one episode as an experiment cell (run, resumed or skipped as the
    experiment runner does): ``cfg['search']`` on that episode's layout (the scenario with its tasks
    fixed, written to ``out/search/episode_<i>.yaml``), ``seconds`` of wall time, stopping at the
    upper bound."""
    root = Path(cfg["out"]) / "search"
    layout = root / f"episode_{episode}.yaml"
    atomic_write_bytes(
        layout, to_yaml({**cfg["scenario"], "tasks": tasks.tolist(), "random_tasks": None}).encode()
    )
    generations = 100_000_000  # wall time is the budget
    overrides = (*cfg["search"], f"scenario={layout}", f"max_seconds={cfg['seconds']}", f"stop_at_fitness={bound}",
                 "seed=0", f"generations={generations}", f"runs_dir={root}", f"name=episode_{episode}")  # fmt: skip
    return Cell(
        "search", episode, overrides, str(root / f"episode_{episode}"), generations, cfg["seconds"], bound
    )


def _search(cell: Cell) -> tuple[float, float]:
    """(best G, wall seconds) of one episode's search, once :func:`run_cell` has run, resumed or
    skipped it."""
    run_cell(cell)
    rows = read_metrics(Path(cell.run_dir) / "metrics.csv")
    return float(best_so_far(rows)[-1]), float(rows[-1]["wall_time"])


def bounds(cfg: dict[str, Any]) -> list[dict[str, float]]:
    """Every held-out episode's row of ``bounds.csv`` (written, with ``summary.md``, into ``out``)."""
    scenario = make_scenario(cfg["scenario"])
    tasks = held_out_tasks(scenario, cfg["episodes"], cfg["seed"])
    upper = upper_bound(scenario, tasks)
    chain = scripted_scores(MOPBSSimulator(scenario), cfg["episodes"], cfg["seed"], ["chain"])["chain"]
    found = [(math.nan, 0.0)] * len(tasks)
    if cfg["seconds"] > 0:
        cells = [search_cell(cfg, t, i, float(upper[i])) for i, t in enumerate(tasks)]
        if cfg["workers"] > 1:
            with get_context("spawn").Pool(cfg["workers"], maxtasksperchild=1) as pool:
                found = pool.map(_search, cells, chunksize=1)
        else:
            found = [_search(c) for c in cells]
    rows = [{"episode": i, "upper_bound": float(upper[i]), "clairvoyant": _best(g, float(chain[i])), "search": g,
             "chain": float(chain[i]), "search_seconds": s} for i, (g, s) in enumerate(found)]  # fmt: skip
    write_bounds(Path(cfg["out"]), rows, cfg)
    return rows


def _best(search: float, chain: float) -> float:
    return chain if math.isnan(search) else max(search, chain)


def write_bounds(out: Path, rows: list[dict[str, float]], cfg: dict[str, Any]) -> None:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_bytes(out / "bounds.csv", text.getvalue().encode())
    mean = {k: sum(r[k] for r in rows) / len(rows) for k in COLUMNS[1:]}
    lines = [f"# The per-episode limit: {len(rows)} held-out episodes (seed {cfg['seed']})", "",
             "| upper bound | clairvoyant lower bound | chains for any N | search seconds per episode |",
             "|---|---|---|---|",
             f"| {mean['upper_bound']:.2f} | {mean['clairvoyant']:.2f} | {mean['chain']:.2f} | {cfg['seconds']} |", "",
             "Search: " + " ".join(cfg["search"])]  # fmt: skip
    atomic_write_bytes(out / "summary.md", ("\n".join(lines) + "\n").encode())
    record = {k: cfg[k] for k in ("episodes", "seed", "seconds", "search")}
    atomic_write_bytes(out / "bounds.yaml", to_yaml({"scenario": cfg["scenario"], **record}).encode())


def read_bounds(out: str | Path) -> dict[str, float]:
    """What a bounds directory ``out`` holds: the means of its ``bounds.csv`` columns, and the
    ``episodes`` and ``seed`` they were computed on (``bounds.yaml``)."""
    out = Path(out)
    with open(out / "bounds.csv") as f:
        rows = list(csv.DictReader(f))
    record = yaml.safe_load((out / "bounds.yaml").read_text())
    means = {k: sum(float(r[k]) for r in rows) / len(rows) for k in COLUMNS[1:]}
    return {**means, "episodes": record["episodes"], "seed": record["seed"]}


def _parse(argv: list[str]) -> dict[str, Any]:
    cfg = compose(argv, entry="bounds")
    for key, low in (("episodes", 1), ("seed", 0), ("seconds", 0), ("workers", 1)):
        check_integer(key, cfg[key], low)
    if not isinstance(cfg["search"], list) or not all(isinstance(s, str) for s in cfg["search"]):
        raise ConfigError(
            f"search={cfg['search']!r} is invalid: must be a list of train overrides (key=value)"
        )
    held_out_tasks(make_scenario(cfg["scenario"]), 1, cfg["seed"])  # a fixed scenario is refused now
    return cfg


def main(argv: Sequence[str] | None = None) -> int:
    def run(cfg: dict[str, Any]) -> None:
        rows = bounds(cfg)
        print((Path(cfg["out"]) / "summary.md").read_text(), end="")
        print(f"{len(rows)} episodes: {Path(cfg['out']) / 'bounds.csv'}")

    return run_cli(__doc__, argv, _parse, run, options=lambda: config_help("bounds", ["scenario"]))


if __name__ == "__main__":
    sys.exit(main())
