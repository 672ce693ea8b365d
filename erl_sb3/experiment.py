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
import signal
import sys
import tempfile
from collections.abc import Sequence
from multiprocessing import get_context
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

import yaml
from tqdm import tqdm

from erl_sb3.config import (
    ConfigError,
    canonical,
    check_keys,
    compose,
    dotted_items,
    parse_value,
    set_key,
    to_yaml,
)
from erl_sb3.peers import PEER_RECORD, peer_checkpoint
from erl_sb3.runs import RESUME_KEYS
from erl_sb3.stats import ALTERNATIVES
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.config_files import config_options, config_path, load_mapping
from erl_sb3.utils.io import STOPS, atomic_write_bytes, best_so_far, budget_spent, read_metrics, run_lock
from erl_sb3.utils.ray_cluster import connect
from erl_sb3.utils.signals import StopSignals
from erl_sb3.utils.threads import resolve_threads

EXPERIMENT_KEYS = ["name", "seeds", "generations", "workers", "executor", "runs_dir", "train", "methods",
                   "baseline", "evaluate", "progress", "primary", "secondary", "retrain"]  # fmt: skip
#: Train keys that may differ between a cell's run and a rerun of its experiment: what a resume may
#: change, and where and with how many threads a cell runs.
RUN_ONLY_KEYS = RESUME_KEYS | {"name", "runs_dir", "threads"}


@dataclasses.dataclass(frozen=True)
class Cell:
    method: str
    seed: int
    overrides: tuple[str, ...]  # train overrides, in order
    run_dir: str
    generations: int  # the experiment's, or the method's own (equal env steps at another population)
    max_seconds: float | None = None  # a wall-time budget: a cell that spent it is done
    stop_at_fitness: float | None = None  # a goal: a cell whose best G reached it is done


def load_experiment(argv: Sequence[str]) -> dict[str, Any]:
    """The experiment config: ``experiment=<name or yaml>`` then ``key=value`` overrides of its keys."""
    argv = list(argv)
    name = next((a.split("=", 1)[1] for a in argv if a.startswith("experiment=")), "paper")
    path = Path(name) if name.endswith((".yaml", ".yml")) else config_path("experiment", name)
    cfg = load_mapping(path, "experiment")
    check_keys(f"experiment {name}", cfg, EXPERIMENT_KEYS)
    cfg.setdefault("retrain", False)  # retrain=true: train again the cells whose settings changed
    for item in argv:
        if item.startswith("experiment="):
            continue
        if "=" not in item:
            raise ConfigError(f"override {item!r} is not key=value (e.g. seeds=3 generations=20)")
        key, raw = item.split("=", 1)
        if key == "seeds":  # a count or a list, whichever the file had
            cfg["seeds"] = parse_value(raw)
            continue
        set_key(cfg, key.lstrip("+"), parse_value(raw), add=key.startswith("+"))
    seeds_of(cfg)  # checks them
    if cfg["executor"] not in ("local", "ray"):
        raise ConfigError(f"executor={cfg['executor']!r} is invalid: choose 'local' or 'ray'")
    if cfg["baseline"] not in cfg["methods"]:
        raise ConfigError(f"baseline={cfg['baseline']!r} is not one of the methods {sorted(cfg['methods'])}")
    check_primary(cfg)
    check_secondary(cfg)
    return cfg


PRIMARY_METRICS = (
    "final",
    "curve_mean",
    "fitness_at_steps",
    "fitness_at_seconds",
    "seconds_to_fitness",
    "heldout",
    "heldout_shifted",
    "eval_final",
    "eval_at_steps",
    "eval_at_seconds",
)
#: The metrics scored on held-out episodes (``evaluate``; ``heldout_shifted``: ``evaluate.shifted``).
HELDOUT_METRICS = ("heldout", "heldout_shifted")
#: The metrics' and the goal's old names, still taken for the new, domain-neutral ones.
METRIC_ALIASES = {"g_at_steps": "fitness_at_steps", "g_at_seconds": "fitness_at_seconds",
                  "seconds_to_g": "seconds_to_fitness", "g": "fitness"}  # fmt: skip
PRIMARY_TESTS = ("mannwhitney", "welch")
#: The tests' budget keys: {key: (the metrics it goes with, its unit, how a summary says it)}.
BUDGETS = {"steps": (("fitness_at_steps", "eval_at_steps"), "env steps", "at {:.3g} env steps"),
           "seconds": (("fitness_at_seconds", "eval_at_seconds"), "wall seconds", "within {:.3g} wall seconds"),
           "fitness": (("seconds_to_fitness",), "fitness to reach", "to fitness {:g} (inf: never reached)")}  # fmt: skip
#: ``steps: final`` in a test: the median final env steps of its baseline's runs (equal frames).
FINAL_STEPS = "final"


def budget_key(metric: str) -> str | None:
    """The budget key that goes with a test's metric (``steps``, ``seconds``, ``fitness``), or None."""
    return next((key for key, (metrics, *_) in BUDGETS.items() if metric in metrics), None)


def check_primary(cfg: dict[str, Any]) -> dict[str, Any] | None:
    """The experiment's pre-registered test with its defaults filled in, or None; a bad key or value
    is a ConfigError naming what is valid. ``methods`` defaults to every method but the baseline."""
    primary = cfg.get("primary")
    return None if primary is None else check_test(cfg, primary, "primary", cfg["baseline"])


def check_secondary(cfg: dict[str, Any]) -> list[dict[str, Any]]:
    """The experiment's declared secondary tests, each as :func:`check_test` fills it in; each may
    name its own ``baseline`` (the experiment's by default)."""
    tests = cfg.get("secondary") or []
    if not isinstance(tests, list):
        raise ConfigError(f"secondary={tests!r} is invalid: give a list of tests, each as primary is")
    checked = []
    for i, test in enumerate(tests):
        if not isinstance(test, dict):
            raise ConfigError(f"secondary[{i}]={test!r} is invalid: give a mapping {{metric, baseline, ...}}")
        baseline = test.get("baseline", cfg["baseline"])
        if baseline not in cfg["methods"]:
            raise ConfigError(
                f"secondary[{i}].baseline={baseline!r} is not one of the methods {sorted(cfg['methods'])}"
            )
        rest = {k: v for k, v in test.items() if k != "baseline"}
        checked.append({**check_test(cfg, rest, f"secondary[{i}]", baseline), "baseline": baseline})
    return checked


def check_test(cfg: dict[str, Any], test: Any, where: str, baseline: str) -> dict[str, Any]:
    """A declared test (``primary`` or one of ``secondary``) against ``baseline``, with its defaults
    filled in; a bad key or value is a ConfigError naming ``where`` and what is valid."""
    if not isinstance(test, dict):
        raise ConfigError(f"{where}={test!r} is invalid: give a mapping {{metric, test, ...}} or null")
    test = {
        METRIC_ALIASES.get(k, k): METRIC_ALIASES.get(v, v) if k == "metric" else v for k, v in test.items()
    }
    check_keys(where, test, ["metric", *BUDGETS, "test", "alternative", "alpha", "methods"])
    others = [m for m in cfg["methods"] if m != baseline]
    p = {**dict.fromkeys(BUDGETS), "test": "mannwhitney", "alternative": "greater", "alpha": 0.05, "methods": others,
         **test}  # fmt: skip
    checks = [
        ("metric", p.get("metric") in PRIMARY_METRICS, f"choose from {list(PRIMARY_METRICS)}"),
        ("test", p["test"] in PRIMARY_TESTS, f"choose from {list(PRIMARY_TESTS)}"),
        ("alternative", p["alternative"] in ALTERNATIVES, f"choose from {list(ALTERNATIVES)}"),
        ("alpha", isinstance(p["alpha"], float) and 0 < p["alpha"] < 1, "a number in (0, 1)"),
        ("methods", isinstance(p["methods"], list) and p["methods"] and set(p["methods"]) <= set(others),
         f"a non-empty list of methods other than the baseline: {others}"),
    ]  # fmt: skip
    for key, (metrics, unit, _) in BUDGETS.items():  # each budget goes with its metrics, and only with them
        value = p[key]
        number = isinstance(value, int | float) and not isinstance(value, bool) and value > 0
        final = key == "steps" and value == FINAL_STEPS
        valid = f"a positive number of {unit} with metric in {list(metrics)}, and only then"
        if key == "steps":
            valid += f" ({FINAL_STEPS!r}: the median final env steps of the baseline's runs)"
        checks.append((key, (p["metric"] not in metrics) == (value is None) and (value is None or number or final),
                       valid))  # fmt: skip
    for key, ok, valid in checks:
        if not ok:
            raise ConfigError(f"{where}.{key}={p.get(key)!r} is invalid: {valid}")
    if p["metric"] == "heldout" and not cfg.get("evaluate"):
        raise ConfigError(
            f"{where}.metric='heldout' needs the held-out episodes it is measured on: "
            "evaluate={scenario: ..., episodes: ..., seed: ...}"
        )
    if p["metric"] == "heldout_shifted" and not (cfg.get("evaluate") or {}).get("shifted"):
        raise ConfigError(
            f"{where}.metric='heldout_shifted' needs the shifted family it is measured on: "
            "evaluate={scenario: ..., episodes: ..., seed: ..., shifted: <scenario>}"
        )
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


def cell_generations(cfg: dict[str, Any], method: str) -> int:
    """A method's generations: its own ``generations`` (equal env steps at another population), the
    shared ``train``'s, or the experiment's."""
    return _cell_settings(cfg, method).get("generations", cfg["generations"])


def cell_stops(cfg: dict[str, Any], method: str) -> dict[str, float | None]:
    """A method's wall-time budget and goal (``max_seconds`` and ``stop_at_fitness``, its own or the
    shared ``train``'s; None where not set), as :func:`run_finished` takes them."""
    settings = _cell_settings(cfg, method)
    return {key: settings.get(key) for key in STOPS}


def _cell_settings(cfg: dict[str, Any], method: str) -> dict[str, Any]:
    settings = {**(cfg.get("train") or {}), **((cfg.get("methods") or {}).get(method) or {})}
    return {canonical(k): v for k, v in settings.items()}


def make_cells(cfg: dict[str, Any]) -> list[Cell]:
    """Every (method, seed) cell with its full list of train overrides, seed-major; each is
    validated now."""
    from erl_sb3.train import validate

    root = Path(cfg["runs_dir"]) / cfg["name"]
    cells = []
    for method, settings in cfg["methods"].items():
        generations = cell_generations(cfg, method)
        # A finished cell drops its replay buffer unless the experiment asks otherwise.
        settings = {"checkpoint": "light", **cfg["train"], **(settings or {})}
        settings.pop("generations", None)
        overrides = [f"{k}={_yaml_value(v)}" for k, v in settings.items()]
        for seed in seeds_of(cfg):
            run_dir = root / method / f"seed_{seed}"
            args = (*overrides, f"seed={seed}", f"generations={generations}", "progress=false", "log_interval=0",
                    f"runs_dir={root / method}", f"name=seed_{seed}")  # fmt: skip
            composed = compose(args)
            validate(composed)
            check_threads(cfg, method, composed["threads"])
            stops = {key: composed[key] for key in STOPS}
            cells.append(Cell(method, seed, args, str(run_dir), generations, **stops))
    # Seed by seed, every method of a seed before the next: what else runs on the machine meanwhile
    # falls on every method alike, and an experiment stopped midway has whole seeds.
    order = {seed: i for i, seed in enumerate(seeds_of(cfg))}
    return sorted(cells, key=lambda c: order[c.seed])


def check_threads(cfg: dict[str, Any], method: str, threads: Any) -> None:
    """Refuse local workers x threads per cell above the machine's cores: oversubscribed, tiny
    per-step ops spin against each other and every cell runs several times slower."""
    cores = os.cpu_count() or 1
    workers = cfg["workers"] or cores
    per_cell = resolve_threads(threads) or 1  # null (torch's default) runs a cell with 1, as auto
    if cfg["executor"] == "local" and workers * per_cell > cores:
        raise ConfigError(
            f"method {method!r}: workers={workers} x threads={per_cell} = {workers * per_cell} exceeds this "
            f"machine's {cores} cores: lower workers= or the method's threads"
        )


def _yaml_value(value: Any) -> str:
    return (
        value
        if isinstance(value, str)
        else yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()
    )


def run_finished(
    run_dir: Path, generations: int, max_seconds: float | None = None, stop_at_fitness: float | None = None
) -> bool:
    """Whether a run wrote its best policy (a peer: its record, ``peer.yaml``) and all
    ``generations`` rows, spent its ``max_seconds`` of wall time, or reached its goal
    ``stop_at_fitness``."""
    metrics = run_dir / "metrics.csv"
    if not (
        metrics.exists() and ((run_dir / "best_policy.zip").exists() or (run_dir / PEER_RECORD).exists())
    ):
        return False
    rows = read_metrics(metrics)
    if len(rows) >= generations:
        return True
    return bool(rows) and budget_spent(float(rows[-1]["wall_time"]), float(best_so_far(rows)[-1]), max_seconds,
                                       stop_at_fitness) is not None  # fmt: skip


def cell_status(cell: Cell) -> str:
    """``done`` (every generation written and the best policy saved), ``stopped`` or ``new``."""
    run_dir = Path(cell.run_dir)
    if not (run_dir / "metrics.csv").exists():
        return "new"
    return (
        "done"
        if run_finished(run_dir, cell.generations, cell.max_seconds, cell.stop_at_fitness)
        else "stopped"
    )


def changed_settings(cell: Cell) -> dict[str, tuple[Any, Any]]:
    """{dotted key: (what the cell was trained with, what the experiment now says)} for every
    setting that differs, run-only keys aside; empty for a cell that has not run."""
    saved = Path(cell.run_dir) / "config.yaml"
    if not saved.exists():
        return {}
    return settings_changes(yaml.safe_load(saved.read_text()), compose(cell.overrides))


def settings_changes(old_cfg: dict[str, Any], new_cfg: dict[str, Any]) -> dict[str, tuple[Any, Any]]:
    """{dotted key: (old, new)} for every train setting that differs between two configs, the
    run-only keys aside. A key the old config lacks did not exist then: not a change."""
    old, new = dotted_items(old_cfg), dotted_items(new_cfg)
    return {
        k: (old[k], v)
        for k, v in new.items()
        if k.split(".")[0] not in RUN_ONLY_KEYS and k in old and old[k] != v
    }


def check_cells(cfg: dict[str, Any], cells: list[Cell]) -> list[Cell]:
    """The cells whose settings changed since they ran. Without ``retrain`` they are refused,
    naming each cell and key, so that a report never labels old runs with new settings."""
    changed = {c: d for c in cells if (d := changed_settings(c))}
    if changed and not cfg["retrain"]:
        listing = "; ".join(
            f"{c.method}/seed_{c.seed}: " + ", ".join(f"{k} {a!r} -> {b!r}" for k, (a, b) in d.items())
            for c, d in list(changed.items())[:5]
        )
        more = f" (and {len(changed) - 5} more)" if len(changed) > 5 else ""
        raise ConfigError(
            f"{len(changed)} cells of {cfg['name']!r} ran with other settings: {listing}{more}. "
            "Rerun with retrain=true to train them again, or give the experiment another name="
        )
    return list(changed)


def resumable(run_dir: Path) -> bool:
    """Whether a stopped run has a checkpoint to go on from: MERL's, or a BenchMARL peer's."""
    from erl_sb3.merl.checkpoint import CHECKPOINT

    return (run_dir / CHECKPOINT).exists() or peer_checkpoint(run_dir) is not None


def plan_cell(cell: Cell) -> str:
    """What running the cell will do: ``skipped`` (done), ``resumed`` (stopped, with a checkpoint)
    or ``ran`` (from the start: new, or stopped before its first checkpoint, or RL-only)."""
    status = cell_status(cell)
    if status == "done":
        return "skipped"
    return "resumed" if status == "stopped" and resumable(Path(cell.run_dir)) else "ran"


def run_cell(cell: Cell) -> tuple[str, int, str]:
    """Train one cell into its run directory (resuming a stopped MERL cell); returns its status."""
    from erl_sb3.train import parse_cli, train

    status = plan_cell(cell)
    if status == "skipped":
        return cell.method, cell.seed, status
    run_dir = Path(cell.run_dir)
    if status == "resumed":  # with the cell's budget as it stands now: a larger one goes on
        budget = [f"{key}={_yaml_value(getattr(cell, key))}" for key in STOPS]
        cfg = parse_cli(
            [
                f"resume={run_dir}",
                f"generations={cell.generations}",
                *budget,
                "progress=false",
                "log_interval=0",
            ]
        )
    else:
        shutil.rmtree(run_dir, ignore_errors=True)
        cfg = parse_cli(list(cell.overrides))
    cfg["threads"] = resolve_threads(cfg["threads"]) or 1  # one core per cell: the cells are the parallelism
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


class ExperimentStopped(KeyboardInterrupt):
    """The driver was stopped by a signal; ``results`` are the cells' statuses, those it stopped
    among them (``stopped``: with a checkpoint; ``stopped_early``: before its first one)."""

    def __init__(self, signum: int, results: list[tuple[str, int, str]] | None = None) -> None:
        self.results = results or []
        counts = {s: sum(r[2] == s for r in self.results) for s in STOP_STATUSES}
        said = ", ".join(f"{n} {STOP_STATUSES[s]}" for s, n in counts.items() if n)
        super().__init__(
            f"experiment stopped by signal {signum}: {said or 'no cell was running'}; rerun to go on"
        )
        self.exit_status = 128 + signum  # the shell's convention: 130 for SIGINT, 143 for SIGTERM

    def __reduce__(self) -> tuple[type, tuple[int, list[tuple[str, int, str]]]]:
        return type(self), (self.exit_status - 128, self.results)


#: What became of the cells that a stopped driver was running, as its exit line says it.
STOP_STATUSES = {
    "stopped": "stopped with a checkpoint (a rerun resumes them)",
    "stopped_early": "stopped before their first checkpoint (a rerun starts them over)",
    "failed": "failed",
}


def cell_result(cell: Cell, exitcode: int | None, planned: str, told: bool) -> str:
    """A cell process's status from its exit code: ``planned`` on 0; stopped when it stopped itself
    (:data:`STOPPED_EXIT`) or, once ``told`` to stop, died of the driver's SIGTERM while it was
    starting up (before its handler was in place): ``stopped`` if it has a checkpoint to resume,
    else ``stopped_early``; anything else ``failed``."""
    if exitcode == 0:
        return planned
    if exitcode == STOPPED_EXIT or (told and exitcode == -signal.SIGTERM):
        return "stopped" if resumable(Path(cell.run_dir)) else "stopped_early"
    return "failed"


def run_experiment(cfg: dict[str, Any]) -> list[tuple[str, int, str]]:
    """Run every cell of the experiment; returns (method, seed, status) per cell, the status one of
    ``skipped``, ``ran``, ``resumed`` or ``failed``. One driver at a time per experiment folder."""
    cells = make_cells(cfg)
    root = Path(cfg["runs_dir"]) / cfg["name"]
    with run_lock(root):
        for cell in check_cells(cfg, cells):  # retrain=true: these start again
            shutil.rmtree(cell.run_dir)
        atomic_write_bytes(root / "experiment.yaml", to_yaml(cfg).encode())
        todo = [c for c in cells if cell_status(c) != "done"]
        results = [(c.method, c.seed, "skipped") for c in cells if c not in todo]
        bar = tqdm(total=len(cells), initial=len(results), desc=cfg["name"], unit="cell",
                   disable=not cfg["progress"], file=sys.stderr)  # fmt: skip
        try:
            if cfg["executor"] == "ray":
                results += _run_ray(todo, bar)
            else:
                results += _run_local(todo, cfg["workers"] or os.cpu_count() or 1, bar)
        finally:
            bar.close()
    return results


#: A cell process's exit status after a signal stopped it (checkpoint written).
STOPPED_EXIT = 3


def _cell_main(cell: Cell, driver: int) -> None:
    """One cell in its own process. It sits in a process group of its own, so that a Ctrl-C reaches
    the driver alone, which then tells every cell once; on Linux the kernel sends it SIGTERM if the
    driver dies (PR_SET_PDEATHSIG), so no cell outlives its driver."""
    from erl_sb3.train import TrainingStopped
    from erl_sb3.utils.memory import retain_freed_memory

    os.setpgrp()
    retain_freed_memory()
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    if os.getppid() != driver:  # the driver died before the line above
        sys.exit(STOPPED_EXIT)
    try:
        run_cell(cell)
    except TrainingStopped:
        sys.exit(STOPPED_EXIT)


def _run_local(cells: list[Cell], workers: int, bar: tqdm) -> list[tuple[str, int, str]]:
    """At most ``workers`` cells at a time, each in a fresh process; a cell whose process fails or is
    killed is reported ``failed`` and the others go on."""
    ctx = get_context("spawn")
    pending, running, results = list(cells), {}, []
    stop = StopSignals(raise_on_second=False)  # the first stops new cells; a second, the running ones
    stop.install()
    told = False
    try:
        while running or (pending and stop.signal is None):
            while pending and len(running) < workers and stop.signal is None:
                cell = pending.pop(0)
                proc = ctx.Process(
                    target=_cell_main, args=(cell, os.getpid()), name=f"{cell.method}/seed_{cell.seed}"
                )
                planned = plan_cell(cell)
                proc.start()
                running[proc.sentinel] = (proc, cell, planned)
            if stop.signal is not None and not told:
                for proc, _, _ in running.values():
                    os.kill(proc.pid, signal.SIGTERM)
                told = True
            if stop.now:
                break
            for sentinel in wait(list(running), timeout=0.2):
                proc, cell, planned = running.pop(sentinel)
                proc.join()
                status = cell_result(cell, proc.exitcode, planned, told)
                if status == "failed":
                    tqdm.write(
                        f"cell {proc.name} failed (exit status {proc.exitcode}); the other cells go on"
                    )
                results.append((cell.method, cell.seed, status))
                bar.update()
    finally:
        stop.restore()
        for proc, _, _ in running.values():  # only after a second signal or an error in this loop
            proc.kill()
            proc.join()
    if stop.signal is not None:
        raise ExperimentStopped(stop.signal, results)
    return results


def _run_ray(cells: list[Cell], bar: tqdm) -> list[tuple[str, int, str]]:
    ray = connect("executor=ray")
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
    check_cells(cfg, make_cells(cfg))  # validates every cell's train config and what it ran with
    return cfg


def _run(cfg: dict[str, Any]) -> int:
    results = run_experiment(cfg)
    counts = {s: sum(r[2] == s for r in results) for s in ("ran", "resumed", "skipped", "failed")}
    print(f"{len(results)} cells: {counts}; results in {Path(cfg['runs_dir']) / cfg['name']}")
    failed = [f"{m}/seed_{s}" for m, s, status in results if status == "failed"]
    if failed:
        print(f"failed cells (rerun to retry them): {failed}", file=sys.stderr)
        return 1
    return 0


def _help() -> str:
    return (
        f"experiment=<option>: {', '.join(config_options('experiment'))}, or a YAML file\n"
        f"keys (override a file's with key=value): {', '.join(EXPERIMENT_KEYS)}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, _run, options=_help)


if __name__ == "__main__":
    sys.exit(main())
