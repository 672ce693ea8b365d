"""Experiments: methods x seeds as cells of ordinary run directories.

``python -m erl_sb3.experiment experiment=paper [seeds=3] [generations=20] [workers=2] [executor=ray]``

Cells run in parallel worker processes (one per CPU core by default) or as Ray tasks, each into
``<runs_dir>/<experiment>/<method>/seed_<s>/``. A rerun skips finished cells and resumes stopped
MERL cells from their checkpoint (a stopped RL-only cell reruns). ``python -m erl_sb3.report``
turns the directory into figures and tables.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import sys
import tempfile
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import yaml
from tqdm import tqdm

from erl_sb3.config import ConfigError, check_keys, compose, set_key, to_yaml
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.config_files import config_path, load_mapping
from erl_sb3.utils.io import atomic_write_bytes, read_metrics
from erl_sb3.utils.stats import ALTERNATIVES

EXPERIMENT_KEYS = ["name", "seeds", "generations", "workers", "executor", "runs_dir", "train", "methods",
                   "baseline", "evaluate", "progress", "primary"]  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Cell:
    method: str
    seed: int
    overrides: tuple[str, ...]  # train overrides, in order
    run_dir: str
    generations: int  # the experiment's, or the method's own (equal env steps at another population)


def load_experiment(argv: Sequence[str]) -> dict[str, Any]:
    """The experiment config: ``experiment=<name or yaml>`` then ``key=value`` overrides of its keys."""
    argv = list(argv)
    name = next((a.split("=", 1)[1] for a in argv if a.startswith("experiment=")), "paper")
    path = Path(name) if name.endswith((".yaml", ".yml")) else config_path("experiment", name)
    cfg = load_mapping(path, "experiment")
    check_keys(f"experiment {name}", cfg, EXPERIMENT_KEYS)
    for item in argv:
        if item.startswith("experiment="):
            continue
        if "=" not in item:
            raise ConfigError(f"override {item!r} is not key=value (e.g. seeds=3 generations=20)")
        key, raw = item.split("=", 1)
        if key == "seeds":  # a count or a list, whichever the file had
            cfg["seeds"] = yaml.safe_load(raw)
            continue
        set_key(cfg, key.lstrip("+"), yaml.safe_load(raw), add=key.startswith("+"))
    seeds_of(cfg)  # checks them
    if cfg["executor"] not in ("local", "ray"):
        raise ConfigError(f"executor={cfg['executor']!r} is invalid: choose 'local' or 'ray'")
    if cfg["baseline"] not in cfg["methods"]:
        raise ConfigError(f"baseline={cfg['baseline']!r} is not one of the methods {sorted(cfg['methods'])}")
    check_primary(cfg)
    return cfg


PRIMARY_METRICS = ("final", "curve_mean", "g_at_steps")
PRIMARY_TESTS = ("mannwhitney", "welch")


def check_primary(cfg: dict[str, Any]) -> dict[str, Any] | None:
    """The experiment's pre-registered test with its defaults filled in, or None; a bad key or value
    is a ConfigError naming what is valid. ``methods`` defaults to every method but the baseline."""
    primary = cfg.get("primary")
    if primary is None:
        return None
    if not isinstance(primary, dict):
        raise ConfigError(f"primary={primary!r} is invalid: give a mapping {{metric, test, ...}} or null")
    check_keys("primary", primary, ["metric", "steps", "test", "alternative", "alpha", "methods"])
    others = [m for m in cfg["methods"] if m != cfg["baseline"]]
    p = {"steps": None, "test": "mannwhitney", "alternative": "greater", "alpha": 0.05, "methods": others,
         **primary}  # fmt: skip
    checks = [
        ("metric", p.get("metric") in PRIMARY_METRICS, f"choose from {list(PRIMARY_METRICS)}"),
        ("test", p["test"] in PRIMARY_TESTS, f"choose from {list(PRIMARY_TESTS)}"),
        ("alternative", p["alternative"] in ALTERNATIVES, f"choose from {list(ALTERNATIVES)}"),
        ("alpha", isinstance(p["alpha"], float) and 0 < p["alpha"] < 1, "a number in (0, 1)"),
        ("methods", isinstance(p["methods"], list) and p["methods"] and set(p["methods"]) <= set(others),
         f"a non-empty list of methods other than the baseline: {others}"),
        ("steps", (p["metric"] != "g_at_steps") == (p["steps"] is None) and (p["steps"] is None or (
            isinstance(p["steps"], int | float) and not isinstance(p["steps"], bool) and p["steps"] > 0)),
         "a positive number of env steps with metric=g_at_steps, and only then"),
    ]  # fmt: skip
    for key, ok, valid in checks:
        if not ok:
            raise ConfigError(f"primary.{key}={p.get(key)!r} is invalid: {valid}")
    return p


def seeds_of(cfg: dict[str, Any]) -> list[int]:
    """The experiment's seeds: ``seeds: n`` means 0 .. n-1; a list is taken as it is."""
    seeds = cfg["seeds"]
    if isinstance(seeds, int) and not isinstance(seeds, bool) and seeds > 0:
        return list(range(seeds))
    ok = (
        isinstance(seeds, list)
        and seeds
        and all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
    )
    if not ok or len(set(seeds)) != len(seeds):
        raise ConfigError(
            f"seeds={seeds!r} is invalid: give a count (seeds=10) or a list of distinct ints (seeds=[10,11])"
        )
    return list(seeds)


def make_cells(cfg: dict[str, Any]) -> list[Cell]:
    """Every (method, seed) cell with its full list of train overrides; each is validated now."""
    from erl_sb3.train import validate

    root = Path(cfg["runs_dir"]) / cfg["name"]
    cells = []
    for method, settings in cfg["methods"].items():
        settings = {**cfg["train"], **(settings or {})}
        generations = settings.pop("generations", cfg["generations"])
        overrides = [f"{k}={_yaml_value(v)}" for k, v in settings.items()]
        for seed in seeds_of(cfg):
            run_dir = root / method / f"seed_{seed}"
            args = (*overrides, f"seed={seed}", f"generations={generations}", "progress=false",
                    f"runs_dir={root / method}", f"name=seed_{seed}")  # fmt: skip
            validate(compose(args))
            cells.append(Cell(method, seed, args, str(run_dir), generations))
    return cells


def _yaml_value(value: Any) -> str:
    return (
        value
        if isinstance(value, str)
        else yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()
    )


def cell_status(cell: Cell) -> str:
    """``done`` (every generation written and the best policy saved), ``stopped`` or ``new``."""
    run_dir = Path(cell.run_dir)
    metrics = run_dir / "metrics.csv"
    if not metrics.exists():
        return "new"
    rows = len(read_metrics(metrics))
    return "done" if rows >= cell.generations and (run_dir / "best_policy.zip").exists() else "stopped"


def run_cell(cell: Cell) -> tuple[str, int, str]:
    """Train one cell into its run directory (resuming a stopped MERL cell); returns its status."""
    from erl_sb3.train import parse_cli, train
    from erl_sb3.utils.runs import CHECKPOINT

    status = cell_status(cell)
    if status == "done":
        return cell.method, cell.seed, "skipped"
    run_dir = Path(cell.run_dir)
    cfg = parse_cli(list(cell.overrides))
    if status == "stopped" and cfg["algorithm"] == "merl" and (run_dir / CHECKPOINT).exists():
        cfg = parse_cli([f"resume={run_dir}", f"generations={cell.generations}", "progress=false"])
        status = "resumed"
    else:
        shutil.rmtree(run_dir, ignore_errors=True)
        status = "ran"
    cfg["threads"] = cfg["threads"] or 1  # one core per cell: the cells are the parallelism
    train(cfg)
    return cell.method, cell.seed, status


def _pack(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def _unpack(files: dict[str, bytes], root: Path) -> None:
    for rel, data in files.items():
        atomic_write_bytes(root / rel, data)


def run_cell_remote(cell: Cell, files: dict[str, bytes]) -> tuple[tuple[str, int, str], dict]:
    """A Ray task: run the cell in a scratch folder on whichever machine, ship the folder back."""
    with tempfile.TemporaryDirectory() as scratch:
        local = Path(scratch) / "cell"
        _unpack(files, local)
        here = {"runs_dir": f"runs_dir={scratch}", "name": "name=cell"}
        overrides = tuple(here.get(o.split("=", 1)[0], o) for o in cell.overrides)
        moved = dataclasses.replace(cell, run_dir=str(local), overrides=overrides)
        if files:  # a resumed checkpoint remembers where it was written: point its config here
            _fix_paths(local)
        result = run_cell(moved)
        return result, _pack(local)


def run_experiment(cfg: dict[str, Any]) -> list[tuple[str, int, str]]:
    """Run every cell of the experiment; returns (method, seed, status) per cell."""
    cells = make_cells(cfg)
    root = Path(cfg["runs_dir"]) / cfg["name"]
    root.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(root / "experiment.yaml", to_yaml(cfg).encode())
    todo = [c for c in cells if cell_status(c) != "done"]
    results = [(c.method, c.seed, "skipped") for c in cells if c not in todo]
    bar = tqdm(total=len(cells), initial=len(results), desc=cfg["name"], unit="cell",
               disable=not cfg["progress"], file=sys.stderr)  # fmt: skip
    try:
        if cfg["executor"] == "ray":
            results += _run_ray(todo, bar)
        else:
            workers = cfg["workers"] or os.cpu_count() or 1
            with ProcessPoolExecutor(
                max_workers=min(workers, max(len(todo), 1)), mp_context=get_context("spawn")
            ) as pool:
                futures = [pool.submit(run_cell, c) for c in todo]
                for future in as_completed(futures):
                    results.append(future.result())
                    bar.update()
    finally:
        bar.close()
    return results


def _run_ray(cells: list[Cell], bar: tqdm) -> list[tuple[str, int, str]]:
    try:
        import ray
    except ImportError as e:
        raise ConfigError("executor=ray needs Ray: pip install 'erl-sb3[ray]'") from e
    if not ray.is_initialized():
        ray.init(address=os.environ.get("RAY_ADDRESS"), log_to_driver=False)
    task = ray.remote(num_cpus=1)(run_cell_remote)
    pending = {}
    for cell in cells:
        local = Path(cell.run_dir)
        files = _pack(local) if cell_status(cell) == "stopped" else {}
        pending[task.remote(cell, files)] = cell
    results = []
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        cell = pending.pop(ready[0])
        result, files = ray.get(ready[0])
        shutil.rmtree(cell.run_dir, ignore_errors=True)
        _unpack(files, Path(cell.run_dir))
        _fix_paths(Path(cell.run_dir))
        results.append(result)
        bar.update()
    return results


def _fix_paths(run_dir: Path) -> None:
    """Point a moved run directory's config at where it now lies (``runs_dir`` and ``name``)."""
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    cfg.update(runs_dir=str(run_dir.parent), name=run_dir.name)
    atomic_write_bytes(run_dir / "config.yaml", to_yaml(cfg).encode())


def _parse(argv: list[str]) -> dict[str, Any]:
    cfg = load_experiment(argv)
    make_cells(cfg)  # validates every cell's train config
    return cfg


def _run(cfg: dict[str, Any]) -> None:
    results = run_experiment(cfg)
    counts = {s: sum(r[2] == s for r in results) for s in ("ran", "resumed", "skipped")}
    print(f"{len(results)} cells: {counts}; results in {Path(cfg['runs_dir']) / cfg['name']}")


def main(argv: Sequence[str] | None = None) -> int:
    stopped = "experiment stopped: the running cells wrote checkpoints; rerun to resume"
    return run_cli(__doc__, argv, _parse, _run, stopped=stopped)


if __name__ == "__main__":
    sys.exit(main())
