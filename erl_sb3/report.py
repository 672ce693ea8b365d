"""Figures and statistics of an experiment: ``python -m erl_sb3.report runs/<experiment>``.

Reads the cells' ``metrics.csv`` (no training), and writes into ``<experiment>/report/``:

* ``training_curves.png``: mean best G per generation +- standard error, one curve per method
  (the paper's Fig. 5);
* ``final_scores.md`` / ``.csv``: per method the final best G's mean, standard error, IQM with a
  stratified-bootstrap 95% CI, % change of the mean versus the baseline and Welch's t-test p-value
  versus the baseline; then the mean of the best-so-far curves (area under the learning curve over
  the generations) and its Welch p-value;
* ``env_step_curves.png``: best G against env steps (the cost every method is compared at): each
  seed on a common grid, the mean over seeds and its 95% bootstrap band;
* ``summary.md``: the experiment's pre-registered test first (``primary`` in its config;
  ``primary.csv``), then every other comparison, labelled exploratory (``comparisons.csv``: mean
  difference with Welch's CI, P(X > Y) with a bootstrap CI, Mann-Whitney p, Holm-adjusted), the best
  G within fixed env-step budgets (``budgets.csv``), the env steps each method took to reach the
  baseline's final G, paired by seed (``steps_to_baseline.csv``), and the migrants' fates
  (``migrant_fates.csv``);
* ``trajectory_<method>.png``: each method's best policy (over its seeds), as in Figs. 6-8;
* with ``evaluate`` in the experiment config: ``heldout.md`` / ``.csv`` and ``heldout.png``, the G
  distribution of every best policy on held-out episodes beside a uniform random policy, and
  ``heldout_seeds.csv``, each cell's mean there (the ``heldout`` metric of the pre-registered test);
  with ``evaluate.shifted``, a second scenario (a shifted family), the same as ``heldout_shifted*``
  (the ``heldout_shifted`` metric).

"Best G" at a generation is the best fitness seen so far in that run.
"""

from __future__ import annotations

import csv
import functools
import io
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from erl_sb3.ea.operators import FATES
from erl_sb3.stats import (
    BOOTSTRAP_RESAMPLES,
    holm,
    iqm,
    iqm_ci,
    mannwhitney_p,
    mean_difference_ci,
    probability_of_improvement,
    probability_of_improvement_ci,
    welch_p,
)
from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.io import (
    atomic_save_figure,
    atomic_write_bytes,
    best_so_far,
    curve_score,
    eval_within,
    fitness_at_seconds,
    fitness_at_steps,
    g_within,
    pyplot,
    read_metrics,
    steps_to_reach,
)

FIXED_BUDGETS = (1e5, 5e5, 1e6, 1e7)  # 5e5: the equal-env-steps budget of the benchmarks
GRID_POINTS = 200
#: {method: {seed: its metrics rows}}
Runs = dict[str, dict[int, list[dict[str, str]]]]


def load_runs(exp_dir: Path) -> Runs:
    """{method: {seed: metrics rows}} from every cell with a metrics.csv that has a row."""
    runs: Runs = {}
    for metrics in sorted(exp_dir.glob("*/seed_*/metrics.csv")):
        rows = read_metrics(metrics)
        if rows:
            seed = int(metrics.parent.name.removeprefix("seed_"))
            runs.setdefault(metrics.parent.parent.name, {})[seed] = rows
    return runs


def unfinished_cells(exp_dir: Path, runs: Runs, cfg: dict[str, Any]) -> list[str]:
    """``method/seed_<s>`` of every cell that has not written all its generations and its best
    policy, as the experiment config (``experiment.yaml``) sets them; none without one."""
    from erl_sb3.experiment import cell_generations, cell_stops, run_finished

    if "generations" not in cfg:
        return []
    return [
        f"{m}/seed_{s}"
        for m, seeds in runs.items()
        for s in seeds
        if not run_finished(exp_dir / m / f"seed_{s}", cell_generations(cfg, m), **cell_stops(cfg, m))
    ]


def curves_of(runs: Runs) -> dict[str, dict[int, np.ndarray]]:
    """{method: {seed: best-so-far G per generation}}."""
    return {m: {s: best_so_far(rows) for s, rows in seeds.items()} for m, seeds in runs.items()}


def load_curves(exp_dir: Path) -> dict[str, dict[int, np.ndarray]]:
    """{method: {seed: best-so-far G per generation}} from every cell with a metrics.csv."""
    return curves_of(load_runs(exp_dir))


def final_table(runs: Runs, baseline: str) -> list[dict[str, Any]]:
    """One row per method: statistics of the final best G over its seeds, then the mean over seeds
    of each curve's mean (the normalized area under the learning curve, ``tune objective=mean``)
    with its Welch p-value versus the baseline."""
    finals, areas = per_seed(runs, "final"), per_seed(runs, "curve_mean")
    base, base_area = finals.get(baseline), areas.get(baseline)
    rows = []
    for method, x in finals.items():
        lo, hi = iqm_ci(x)
        rows.append({
            "method": method, "runs": len(x), "mean": float(x.mean()),
            "se": float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else float("nan"),
            "iqm": iqm(x), "iqm_ci_low": lo, "iqm_ci_high": hi,
            "change_vs_baseline_pct": float(100 * (x.mean() - base.mean()) / base.mean())
            if base is not None and base.mean() != 0 else float("nan"),
            "welch_p_vs_baseline": welch_p(x, base) if base is not None and method != baseline else float("nan"),
            "curve_mean": float(areas[method].mean()),
            "curve_mean_welch_p": welch_p(areas[method], base_area)
            if base_area is not None and method != baseline else float("nan"),
        })  # fmt: skip
    return rows


def _write_table(rows: list[dict[str, Any]], out: Path, title: str) -> None:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_bytes(out.with_suffix(".csv"), text.getvalue().encode())
    lines = [f"# {title}", "", *_markdown(rows)]
    atomic_write_bytes(out.with_suffix(".md"), ("\n".join(lines) + "\n").encode())


#: How the report names the references (:func:`erl_sb3.domains.mopbs.scripted.reference_scores`).
REFERENCE_LABELS = {"random": "random walk", "nearest": "nearest-task chain", "relay": "relay chain",
                    "chain": "chains for any N", "hold": "hold position"}  # fmt: skip


def references_of(exp_dir: Path, runs: Runs, baseline: str) -> tuple[dict[str, float], str]:
    """The hand-written references' scores on the domain and scenario the baseline's first cell
    trained on (its ``config.yaml``; :meth:`Domain.references`), and the name of that domain's
    team fitness (MOP-BS: G); none and ``G`` where no cell has one."""
    from erl_sb3.runs import make_domain_of

    for method in sorted(runs, key=lambda m: m != baseline):
        for seed in sorted(runs[method]):
            path = exp_dir / method / f"seed_{seed}" / "config.yaml"
            if path.exists():
                domain = make_domain_of(yaml.safe_load(path.read_text()))
                return domain.references(), domain.score_names[0]
    return {}, "G"


def _reference_lines(ax: Any, references: dict[str, float]) -> None:
    for i, (name, g) in enumerate(references.items()):
        ax.axhline(g, color="0.45", lw=0.9, ls=(0, (1 + i, 2)), label=f"{REFERENCE_LABELS[name]} ({g:.2f})")


def share_of(g: float, best: float) -> float:
    """``g`` as a share of the best scripted score; none where that is not above 0 (a return, on VMAS)."""
    return g / best if best > 0 else float("nan")


def reference_table(
    runs: Runs, references: dict[str, float], values: dict[str, np.ndarray] | None = None, score: str = "G"
) -> list[dict[str, Any]]:
    """Each method's mean final best G (or its mean of ``values``, a test's scores: :func:`headline`)
    as a share of the best scripted score (the hold control is a control, not a plan), beside each
    reference; no share where the best scripted score is not above 0 (a return, on VMAS)."""
    best = max((g for name, g in references.items() if name != "hold"), default=float("nan"))
    values = per_seed(runs, "final") if values is None else values

    share = functools.partial(share_of, best=best)
    mean = f"mean_{score}"  # the domain's team fitness (MOP-BS: G; VMAS: return)
    rows = [
        {"policy": REFERENCE_LABELS[n], mean: g, "share_of_best_scripted": share(g)}
        for n, g in references.items()
    ]
    return rows + [{"policy": m, mean: float(x.mean()), "share_of_best_scripted": share(float(x.mean()))}
                   for m, x in values.items()]  # fmt: skip


def plot_curves(
    curves: dict[str, dict[int, np.ndarray]],
    out: Path,
    title: str,
    references: dict[str, float] | None = None,
) -> None:
    fig, ax = pyplot().subplots(figsize=(7, 4.5), dpi=110)
    _reference_lines(ax, references or {})
    for method, seeds in curves.items():
        n = min(len(c) for c in seeds.values())
        runs = np.stack([c[:n] for c in seeds.values()])
        mean = runs.mean(0)
        se = runs.std(0, ddof=1) / np.sqrt(len(runs)) if len(runs) > 1 else np.zeros(n)
        gens = np.arange(n)
        ax.plot(gens, mean, label=f"{method} (n={len(runs)})")
        ax.fill_between(gens, mean - se, mean + se, alpha=0.25)
    ax.set_xlabel("generation")
    ax.set_ylabel("best G (mean ± s.e.)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    atomic_save_figure(fig, out)


def best_cell(exp_dir: Path, method: str, curves: dict[int, np.ndarray]) -> Path | None:
    for seed in sorted(curves, key=lambda s: (-curves[s][-1], s)):
        zip_path = exp_dir / method / f"seed_{seed}" / "best_policy.zip"
        if zip_path.exists():
            return zip_path
    return None


def heldout_values_of(
    exp_dir: Path, curves: dict[str, dict[int, np.ndarray]], spec: dict[str, Any], out: Path
) -> dict[str, dict[str, np.ndarray]]:
    """{metric: {method: its cells' values}}: ``heldout`` on ``spec['scenario']`` and, where
    ``spec['shifted']`` names a shifted family, ``heldout_shifted`` on it (the same episode count
    and seed, its own bounds ``spec['shifted_bounds']``), each with its tables (:func:`heldout`)."""
    values = {"heldout": heldout(exp_dir, curves, spec, out)}
    if spec.get("shifted"):
        shifted = {**spec, "scenario": spec["shifted"], "bounds": spec.get("shifted_bounds")}
        values["heldout_shifted"] = heldout(exp_dir, curves, shifted, out, "heldout_shifted")
    return values


def heldout(
    exp_dir: Path, curves: dict[str, dict[int, np.ndarray]], spec: dict[str, Any], out: Path,
    name: str = "heldout",
) -> dict[str, np.ndarray]:  # fmt: skip
    """Every cell's best policy on ``spec['episodes']`` held-out episodes, beside a random policy:
    the pooled table and histogram (``<name>.md``, ``<name>.png``), ``<name>_seeds.csv`` (each
    cell's mean G) and, returned, {method: its cells' mean held-out G, in seed order} (the
    ``heldout`` metric)."""
    from erl_sb3.domains.mopbs import MOPBSSimulator, make_scenario
    from erl_sb3.domains.mopbs.scripted import scripted_scores
    from erl_sb3.dqn.weights import load_policy
    from erl_sb3.ea import PopulationEvaluator

    scenario = make_scenario(spec["scenario"])
    sim = MOPBSSimulator(scenario)
    episodes, seed = spec["episodes"], spec["seed"]
    # One batched simulation per method: its seeds share a network shape, but methods may not
    # (experiment=best compares linear heads with the paper's [64, 64] trunk).
    samples: dict[str, np.ndarray] = {}
    per_cell: dict[str, np.ndarray] = {}
    seed_rows = []
    for method, seeds in curves.items():
        paths = {s: exp_dir / method / f"seed_{s}" / "best_policy.zip" for s in sorted(seeds)}
        models = {s: load_policy(p) for s, p in paths.items() if p.exists()}  # cells with a policy
        if models:
            pop = torch.stack([m.parameters_to_vector() for m in models.values()])
            ev = PopulationEvaluator(sim, next(iter(models.values())).population_net).evaluate(
                pop, episodes, torch.Generator().manual_seed(seed)
            )
            samples[method] = ev.episode_fitness.numpy().ravel()
            per_cell[method] = ev.episode_fitness.mean(1).numpy()
            seed_rows += [{"method": method, "seed": s, "mean": float(g)}
                          for s, g in zip(models, per_cell[method], strict=True)]  # fmt: skip
    # The scripted plans on the same held-out task draws (the same generator stream), the random walk first.
    scripted = {n: g.numpy() for n, g in scripted_scores(sim, episodes, seed).items()}
    rnd = scripted.pop("random")
    samples["random_policy"] = rnd
    best = max((float(x.mean()) for x in scripted.values()), default=float("nan"))
    limit = heldout_bounds(spec, episodes, seed)
    rows = [{"method": m, "episodes": len(x), "mean": float(x.mean()), "std": float(x.std()),
             "q10": float(np.quantile(x, 0.1)), "median": float(np.median(x)), "q90": float(np.quantile(x, 0.9)),
             "minus_random": float(x.mean() - rnd.mean()), "share_of_best_scripted": share_of(float(x.mean()), best),
             **_gap_share(float(x.mean()), float(rnd.mean()), limit)}
            for m, x in {**samples, **{REFERENCE_LABELS[n]: x for n, x in scripted.items()}}.items()]  # fmt: skip
    title = f"Held-out evaluation on {spec['scenario']} ({episodes} episodes per policy)"
    if limit:
        title += (f"; per-episode limit: upper bound {limit['upper_bound']:.2f}, clairvoyant lower bound "
                  f"{limit['clairvoyant']:.2f}")  # fmt: skip
    _write_table(rows, out / name, title)
    _histogram(samples, scenario.max_global_reward, out / f"{name}.png")
    if seed_rows:
        _write_table(
            seed_rows,
            out / f"{name}_seeds",
            f"Mean held-out G of each cell's best policy ({episodes} episodes)",
        )
    return per_cell


def _histogram(samples: dict[str, np.ndarray], max_g: int, path: Path) -> None:
    """Each method's held-out G as a histogram, one bar per value of G, into ``path``."""
    fig, ax = pyplot().subplots(figsize=(7, 4.5), dpi=110)
    bins = np.arange(-0.5, max_g + 1.5)
    for m, x in samples.items():
        ax.hist(x, bins=bins, alpha=0.45, density=True, label=m)
    ax.set_xlabel("G")
    ax.set_ylabel("fraction of episodes")
    ax.legend()
    fig.tight_layout()
    atomic_save_figure(fig, path)


def heldout_bounds(spec: dict[str, Any], episodes: int, seed: int) -> dict[str, float]:
    """The means of ``spec['bounds']`` (a :mod:`erl_sb3.bounds` directory) where it is given, after
    checking that they were computed on these held-out episodes; else none."""
    if not spec.get("bounds"):
        return {}
    from erl_sb3.bounds import read_bounds

    record = read_bounds(spec["bounds"])
    if (record["episodes"], record["seed"]) != (episodes, seed):
        raise ValueError(
            f"evaluate.bounds={spec['bounds']} holds bounds on {record['episodes']} episodes of seed "
            f"{record['seed']}, the held-out evaluation meets {episodes} of seed {seed}: compute them on "
            f"these (python -m erl_sb3.bounds episodes={episodes} seed={seed} ...)"
        )
    return record


def _gap_share(g: float, random: float, limit: dict[str, float]) -> dict[str, float]:
    """Where bounds are given, ``g``'s share of the gap from the random walk to the clairvoyant
    lower bound (1: as good as the best plan known per episode)."""
    return {"share_of_gap": (g - random) / (limit["clairvoyant"] - random)} if limit else {}


def run_metric(rows: list[dict[str, str]], metric: str, steps: float | None = None) -> float:
    """One run's score: ``final`` best G, ``curve_mean`` (mean of the best-so-far curve over the
    generations), ``fitness_at_steps`` (the best G within ``steps`` env steps), ``fitness_at_seconds`` (within
    ``steps`` wall seconds) or ``seconds_to_fitness`` (the wall seconds to reach G = ``steps``; inf if
    never: lower is better); ``eval_final``, ``eval_at_steps`` and ``eval_at_seconds``: the evaluated
    return (``eval_score``) of the last row, or of the last row within the budget."""
    if metric == "eval_final":
        return eval_within(rows, "env_steps", float("inf"))
    if metric in ("eval_at_steps", "eval_at_seconds"):
        return eval_within(rows, "env_steps" if metric == "eval_at_steps" else "wall_time", steps)
    if metric == "fitness_at_steps":
        return fitness_at_steps(rows, steps)
    if metric == "fitness_at_seconds":
        return fitness_at_seconds(rows, steps)
    if metric == "seconds_to_fitness":
        return steps_to_reach(rows, steps, "wall_time")
    return curve_score(best_so_far(rows), {"final": "final", "curve_mean": "mean"}[metric])


def per_seed(runs: Runs, metric: str, steps: float | None = None) -> dict[str, np.ndarray]:
    """{method: its runs' scores, in seed order}."""
    return {
        m: np.array([run_metric(r, metric, steps) for _, r in sorted(s.items())]) for m, s in runs.items()
    }


def final_env_steps(rows: list[dict[str, str]]) -> float:
    return float(rows[-1]["env_steps"])


def step_grid_curves(
    seeds: dict[int, list[dict[str, str]]], grid: np.ndarray, column: str = "env_steps", score: str = "best"
) -> np.ndarray:
    """(seeds, len(grid)) best G within each grid budget of ``column`` (env steps, or the
    ``wall_time`` seconds), every seed on the same grid; with ``score="eval"`` the evaluated return
    there instead (:func:`eval_within`)."""
    within = eval_within if score == "eval" else g_within
    return np.array([[within(rows, column, b) for b in grid] for _, rows in sorted(seeds.items())])


def bootstrap_mean_band(values: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """95% percentile-bootstrap band of the mean over seeds (axis 0), at every grid point."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(len(values), size=(BOOTSTRAP_RESAMPLES, len(values)))
    means = values[idx].mean(axis=1)
    return np.quantile(means, 0.025, axis=0), np.quantile(means, 0.975, axis=0)


def plot_step_curves(
    runs: Runs,
    out: Path,
    title: str,
    references: dict[str, float] | None = None,
    column: str = "env_steps",
    score: str = "best",
) -> None:
    """Best G (with ``score="eval"``: the evaluated return) against env steps (or, with
    ``column="wall_time"``, wall seconds): each seed (thin), the mean over seeds and its bootstrap
    95% band. A method's grid spans the costs from its
    costliest first generation, where every seed has a result, to its longest run's end; a run that
    ended sooner (its goal reached, its generations done) keeps its final G, as the budget metrics
    count it, so every point averages every seed. Where the methods' costs differ by more than 20×
    (a peer's frames beside MERL's), the cost axis is logarithmic."""
    fig, ax = pyplot().subplots(figsize=(7, 4.5), dpi=110)
    _reference_lines(ax, references or {})
    ends = [max(float(r[-1][column]) for r in seeds.values()) for seeds in runs.values()]
    if min(ends) > 0 and max(ends) > 20 * min(ends):
        ax.set_xscale("log")
    for method, seeds in runs.items():
        start = max(float(r[0][column]) for r in seeds.values())
        end = max(float(r[-1][column]) for r in seeds.values())
        grid = np.linspace(start, max(start, end), GRID_POINTS)
        values = step_grid_curves(seeds, grid, column, score)
        (line,) = ax.plot(grid, values.mean(0), label=f"{method} (n={len(values)})")
        ax.plot(grid, values.T, color=line.get_color(), alpha=0.15, lw=0.7)
        if len(values) > 1:
            ax.fill_between(grid, *bootstrap_mean_band(values), color=line.get_color(), alpha=0.2)
    ax.set_xlabel({"env_steps": "env steps", "wall_time": "wall seconds"}[column])
    ax.set_ylabel(f"{'eval return' if score == 'eval' else 'best G'} (mean, 95% bootstrap CI)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_save_figure(fig, out)


def budgets_of(runs: Runs, primary: dict[str, Any] | None) -> list[float]:
    """The budgets the report tabulates: 1e5, 5e5, 1e6, 1e7 up to the longest run, the pre-registered
    one, and the largest that every run reaches."""
    ends = [final_env_steps(r) for seeds in runs.values() for r in seeds.values()]
    found = {b for b in FIXED_BUDGETS if b <= max(ends)} | {min(ends)}
    if primary is not None and primary["steps"] is not None:
        found.add(float(primary["steps"]))
    return sorted(found)


def budget_table(runs: Runs, budgets: list[float]) -> list[dict[str, Any]]:
    """Per method and budget: how many runs reached it, and the mean, s.e. and IQM of the best G
    within it (a run that ended earlier counts with its final G: it spent less)."""
    rows = []
    for budget in budgets:
        for method, x in per_seed(runs, "fitness_at_steps", budget).items():
            reached = sum(final_env_steps(r) >= budget for r in runs[method].values())
            x = x[~np.isnan(x)]
            rows.append({
                "env_steps": f"{budget:.3g}", "method": method, "runs": len(x), "runs_reaching": reached,
                "mean": float(x.mean()) if len(x) else float("nan"),
                "se": float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else float("nan"),
                "iqm": iqm(x) if len(x) else float("nan"),
            })  # fmt: skip
    return rows


def compare(x: np.ndarray, y: np.ndarray, test: str, alternative: str) -> dict[str, float]:
    """Every effect size and test of ``x`` against the baseline's ``y``. The probability of
    improvement is P(X > Y), or P(X < Y) where ``alternative="less"`` says lower is better (wall
    seconds to a goal)."""
    diff, lo, hi = mean_difference_ci(x, y)
    better, worse = (y, x) if alternative == "less" else (x, y)
    p_lo, p_hi = probability_of_improvement_ci(better, worse)
    p = mannwhitney_p(x, y, alternative) if test == "mannwhitney" else welch_p(x, y, alternative)
    return {"mean": float(x.mean()), "baseline_mean": float(y.mean()), "median": float(np.median(x)),
            "baseline_median": float(np.median(y)), "mean_diff": diff, "diff_ci_low": lo, "diff_ci_high": hi,
            "p_improvement": probability_of_improvement(better, worse), "p_improvement_ci_low": p_lo,
            "p_improvement_ci_high": p_hi, "p": p}  # fmt: skip


def comparison_table(
    values: dict[str, np.ndarray], baseline: str, methods: list[str], test: str, alternative: str
) -> list[dict[str, Any]]:
    """``methods`` against ``baseline``: effect sizes, the test's p and its Holm-adjusted p (the
    methods are one family of comparisons with one baseline)."""
    rows = [{"method": m, "runs": len(values[m]), **compare(values[m], values[baseline], test, alternative)}
            for m in methods]  # fmt: skip
    for row, adjusted in zip(rows, holm([r["p"] for r in rows]), strict=True):
        row["p_holm"] = adjusted
    return rows


def reach_table(runs: Runs, g: float) -> list[dict[str, Any]]:
    """Per method: how many runs reached G = ``g``, and the median wall seconds and env steps at
    which their best G first did (inf for a run that never did)."""
    rows = []
    for method, seeds in runs.items():
        seconds = np.array([steps_to_reach(r, g, "wall_time") for r in seeds.values()])
        steps = np.array([steps_to_reach(r, g) for r in seeds.values()])
        rows.append({"method": method, "runs": len(seeds), "runs_reaching": int(np.isfinite(seconds).sum()),
                     "median_seconds": float(np.median(seconds)), "median_env_steps": float(np.median(steps))})  # fmt: skip
    return rows


def steps_to_baseline(runs: Runs, baseline: str) -> list[dict[str, Any]]:
    """Per method, paired with the baseline's run of the same seed: the env steps it took to reach
    that run's final best G, as a share of what the baseline spent (inf: never). Its median is a
    speed-up measure: at most 0.5 means the baseline's result at half its cost or less.
    Baseline runs that recorded no env steps (metrics without costs) are left out."""
    rows = []
    spent = {s: r for s, r in runs.get(baseline, {}).items() if final_env_steps(r) > 0}
    for method, seeds in runs.items():
        pairs = sorted(set(seeds) & set(spent))
        if method == baseline or not pairs:
            continue
        share = np.array([steps_to_reach(seeds[s], best_so_far(spent[s])[-1]) / final_env_steps(spent[s])
                          for s in pairs])  # fmt: skip
        rows.append({"method": method, "pairs": len(pairs), "median_share": float(np.median(share)),
                     "within_half": int((share <= 0.5).sum()), "never": int(np.isinf(share).sum())})  # fmt: skip
    return rows


def migrant_fates(runs: Runs) -> list[dict[str, Any]]:
    """Per method, over its seeds: how often a migrant was judged, and how often it became an elite,
    a parent (selected) or was discarded (ERL's bookkeeping)."""
    rows = []
    for method, seeds in runs.items():
        fates = [r.get("rl_fate") or "" for rows_ in seeds.values() for r in rows_]
        judged = [f for f in fates if f]
        if judged:
            rows.append({"method": method, "judged": len(judged),
                         **{f: judged.count(f) for f in FATES}})  # fmt: skip
    return rows


def _markdown(rows: list[dict[str, Any]]) -> list[str]:
    cols = list(rows[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in r.values()) + " |"
              for r in rows]  # fmt: skip
    return lines


def test_budget(runs: Runs, test: dict[str, Any], baseline: str) -> float | None:
    """A declared test's budget: its ``steps``, ``seconds`` or ``fitness``; ``steps: final`` is the
    median final env steps of the baseline's runs (equal frames)."""
    from erl_sb3.experiment import FINAL_STEPS, budget_key

    key = budget_key(test["metric"])
    budget = test[key] if key else None
    if budget == FINAL_STEPS:
        budget = float(np.median([final_env_steps(r) for r in runs.get(baseline, {}).values()] or [np.nan]))
    return budget


def headline(runs: Runs, primary: dict[str, Any] | None, baseline: str) -> tuple[str, float | None, str]:
    """The score the references table and the exploratory comparisons use, with its budget and how
    the summary names it: the final best G, or the pre-registered test's evaluated return at its
    budget where that is what it tests (a champion's best fitness on its own episodes overstates it)."""
    if primary is None or not primary["metric"].startswith("eval_"):
        return "final", None, "final best G"
    budget = test_budget(runs, primary, baseline)
    return (
        primary["metric"],
        budget,
        f"evaluated return ({primary['metric']}" + (f" {budget:.3g})" if budget is not None else ")"),
    )


def _test_section(
    runs: Runs,
    test: dict[str, Any],
    baseline: str,
    heldout_values: dict[str, dict[str, np.ndarray]] | None,
    out: Path,
    title: str,
    name: str,
) -> list[str]:
    """A declared test's part of the summary: what was declared, then its table (also ``<name>.csv``).
    With ``steps: final`` the methods are scored at the baseline's median final env steps, and the
    baseline at its runs' ends."""
    from erl_sb3.experiment import BUDGETS, FINAL_STEPS, HELDOUT_METRICS, budget_key

    key = budget_key(test["metric"])
    budget = test_budget(runs, test, baseline)
    held = (heldout_values or {}).get(test["metric"])
    values = held if test["metric"] in HELDOUT_METRICS else per_seed(runs, test["metric"], budget)
    if test.get("steps") == FINAL_STEPS and baseline in values:  # the baseline at its own end
        values[baseline] = per_seed(runs, "eval_final" if test["metric"] == "eval_at_steps" else "final")[
            baseline
        ]
    missing = [m for m in [baseline, *test["methods"]] if m not in (values or {})]
    lines = [f"## {title}", "",
             f"Declared in the experiment config before the runs: {test['metric']}"
             + (" " + BUDGETS[key][2].format(budget) if key else "")
             + f", one {test['test']} test per method ({test['alternative']}) against {baseline}, "
             f"Holm-corrected over {len(test['methods'])} comparisons, alpha {test['alpha']}.", ""]  # fmt: skip
    if missing:
        lines += [f"Not computed: no runs of {missing}.", ""]
    else:
        rows = comparison_table(values, baseline, test["methods"], test["test"], test["alternative"])
        for r in rows:
            r["significant"] = bool(r["p_holm"] < test["alpha"])
        _write_table(rows, out / name, title)
        lines += [*_markdown(rows), ""]
    return lines


def _exploratory_section(
    runs: Runs,
    baseline: str,
    primary: dict[str, Any] | None,
    heldout_values: dict[str, dict[str, np.ndarray]] | None,
    out: Path,
) -> list[str]:
    """The summary's exploratory comparisons against the baseline: final best G (the pre-registered
    test's evaluated return, at its budget, where that is what it tests), and the mean held-out G
    where the held-out test is not the pre-registered one (also as CSV)."""
    others = [m for m in runs if m != baseline]
    metric, budget, what = headline(runs, primary, baseline)
    lines = ["## Exploratory comparisons (not pre-registered)", "",
              f"{what[0].upper()}{what[1:]} against {baseline}: two-sided Mann-Whitney U, Holm-corrected over these "
              "comparisons; P(X > Y) is the probability of improvement with a 95% bootstrap CI; the CI on "
              "the mean difference is Welch's.", ""]  # fmt: skip
    if baseline in runs and others:
        rows = comparison_table(per_seed(runs, metric, budget), baseline, others, "mannwhitney", "two-sided")
        _write_table(rows, out / "comparisons", "exploratory comparisons")
        lines += [*_markdown(rows), ""]
    held = (heldout_values or {}).get("heldout") or {}
    held_others = [m for m in held if m != baseline]
    if baseline in held and held_others and (primary or {}).get("metric") != "heldout":
        rows = comparison_table(held, baseline, held_others, "mannwhitney", "two-sided")
        _write_table(rows, out / "heldout_comparisons", "exploratory comparisons of the mean held-out G")
        lines += [
            f"Mean held-out G of each cell's best policy against {baseline}, as above:",
            "",
            *_markdown(rows),
            "",
        ]
    return lines


def summary(
    runs: Runs, cfg: dict[str, Any], out: Path, heldout_values: dict[str, dict[str, np.ndarray]] | None = None
) -> str:
    """``summary.md``: the pre-registered test first (if the experiment declared one), then every other
    comparison as exploratory, the budget table and the migrants' fates; the tables also as CSV.
    ``heldout_values`` are the cells' mean held-out G by metric (:func:`heldout_values_of`), which
    ``metric=heldout`` (and ``heldout_shifted``) tests test and which are otherwise compared as
    exploratory."""
    from erl_sb3.experiment import check_primary, check_secondary

    baseline = cfg.get("baseline", "ea_only")
    primary = check_primary(cfg) if cfg.get("methods") else None
    lines = [f"# {cfg.get('name', out.parent.name)}: summary (baseline {baseline})", ""]
    if cfg.get("unfinished"):
        how = (
            "included, as they stand"
            if cfg["include_unfinished"]
            else "left out (include_unfinished=true counts them)"
        )
        lines += [f"**{len(cfg['unfinished'])} unfinished cells {how}:** {', '.join(cfg['unfinished'])}", ""]
    references = cfg.get("references") or {}
    if references:
        metric, budget, what = headline(runs, primary, baseline)
        rows = reference_table(runs, references, per_seed(runs, metric, budget), cfg.get("score", "G"))
        _write_table(rows, out / "references", "scores beside the hand-written references")
        lines += ["## Beside the hand-written references", "",
                  f"The mean {what} of each method, and the mean score of each scripted policy (200 episodes of the "
                  "baseline's scenario), as a share of the best scripted plan; the hold-position control keeps every "
                  "agent where it starts (MOP-BS: every robot at the base).", "", *_markdown(rows), ""]  # fmt: skip
    if primary is not None:
        lines += _test_section(runs, primary, baseline, heldout_values, out, "Pre-registered test", "primary")
    for i, test in enumerate(check_secondary(cfg) if cfg.get("methods") else []):
        lines += _test_section(runs, test, test["baseline"], heldout_values, out,
                               f"Declared secondary test {i + 1}", f"secondary_{i + 1}")  # fmt: skip
    lines += _exploratory_section(runs, baseline, primary, heldout_values, out)
    if primary is not None and primary["metric"] == "seconds_to_fitness":
        goal = reach_table(runs, primary["fitness"])
        _write_table(
            goal, out / "reach_goal", f"wall seconds and env steps to reach G = {primary['fitness']:g}"
        )
        lines += [f"## Wall seconds and env steps to reach G = {primary['fitness']:g}", "",
                  "Medians over each method's runs (inf: more than half never reached it).", "",
                  *_markdown(goal), ""]  # fmt: skip
    budgets = budget_table(runs, budgets_of(runs, primary))
    score = cfg.get("score", "G")  # the best training fitness: MOP-BS's G, a VMAS task's training return
    _write_table(budgets, out / "budgets", f"best {score} within each env-step budget")
    lines += [f"## Best {score} within each env-step budget", "", *_markdown(budgets), ""]
    reach = steps_to_baseline(runs, baseline)
    if reach:
        _write_table(reach, out / "steps_to_baseline", f"env steps to reach {baseline}'s final best G")
        lines += [f"## Env steps to reach {baseline}'s final best G (exploratory)", "",
                  f"Each seed paired with {baseline}'s run of the same seed; the share is of what that run spent "
                  "(inf: never reached).", "", *_markdown(reach), ""]  # fmt: skip
    fates = migrant_fates(runs)
    if fates:
        _write_table(fates, out / "migrant_fates", "migrant fates")
        lines += ["## Migrant fates (at the selection after each migration)", "", *_markdown(fates), ""]
    text = "\n".join(lines)
    atomic_write_bytes(out / "summary.md", text.encode())
    return text


def report(exp_dir: str | Path, include_unfinished: bool = False) -> Path:
    """Write the report of the experiment in ``exp_dir``; returns the report folder. Unfinished
    cells are left out of every figure and statistic (and named in ``summary.md``) unless
    ``include_unfinished``."""
    exp_dir = Path(exp_dir)
    cfg_path = exp_dir / "experiment.yaml"
    cfg = yaml.safe_load(cfg_path.read_text()) if cfg_path.exists() else {}
    runs = load_runs(exp_dir)
    unfinished = unfinished_cells(exp_dir, runs, cfg)
    if unfinished and not include_unfinished:
        for cell in unfinished:
            method, seed = cell.split("/seed_")
            del runs[method][int(seed)]
        runs = {m: seeds for m, seeds in runs.items() if seeds}
    curves = curves_of(runs)
    if not curves:
        raise FileNotFoundError(
            f"{exp_dir}: no finished <method>/seed_<s> cell (include_unfinished=true shows the rest)"
        )
    baseline = cfg.get("baseline", "ea_only")
    out = exp_dir / "report"
    out.mkdir(exist_ok=True)
    name = cfg.get("name", exp_dir.name)
    references, score = references_of(exp_dir, runs, baseline)
    cfg = {
        **cfg,
        "unfinished": unfinished,
        "include_unfinished": include_unfinished,
        "references": references,
        "score": score,
    }
    plot_curves(curves, out / "training_curves.png", f"{name}: best G per generation", references)
    plot_step_curves(runs, out / "env_step_curves.png", f"{name}: best G against env steps", references)
    plot_step_curves(runs, out / "wall_time_curves.png", f"{name}: best G against wall seconds", references,
                     column="wall_time")  # fmt: skip
    if all(r.get("eval_score") for seeds in runs.values() for rows in seeds.values() for r in rows):
        for column, file, axis in (("env_steps", "eval_env_step_curves", "env steps"),
                                   ("wall_time", "eval_wall_time_curves", "wall seconds")):  # fmt: skip
            plot_step_curves(runs, out / f"{file}.png", f"{name}: evaluated return against {axis}", references,
                             column=column, score="eval")  # fmt: skip
    heldout_values = heldout_values_of(exp_dir, curves, cfg["evaluate"], out) if cfg.get("evaluate") else None
    summary(runs, cfg, out, heldout_values)
    _write_table(
        final_table(runs, baseline), out / "final_scores", f"{name}: final best G (baseline {baseline})"
    )
    _draw_best_policies(exp_dir, curves, out)
    return out


def _draw_best_policies(exp_dir: Path, curves: dict[str, dict[int, np.ndarray]], out: Path) -> None:
    """``trajectory_<method>.png``: one episode of each method's best policy over its seeds."""
    from erl_sb3.domains import make_domain, saved_domain
    from erl_sb3.dqn.weights import load_policy, zip_settings
    from erl_sb3.ea import PopulationEvaluator
    from erl_sb3.runs import draw_policy

    for method, seeds in curves.items():
        path = best_cell(exp_dir, method, seeds)
        if path is None:
            continue
        model = load_policy(path)
        evaluator = PopulationEvaluator(make_domain(saved_domain(zip_settings(path))), model.population_net)
        draw_policy(evaluator, model.parameters_to_vector(), out / f"trajectory_{method}.png", 0)


def _parse(argv: list[str]) -> tuple[Path, bool]:
    options = {"include_unfinished=true": True, "include_unfinished=false": False}
    flags = [a for a in argv if a in options]
    dirs = [a for a in argv if a not in options]
    if len(dirs) != 1:
        raise ValueError("usage: python -m erl_sb3.report runs/<experiment> [include_unfinished=true]")
    if not load_curves(Path(dirs[0])):
        raise FileNotFoundError(f"{dirs[0]}: no <method>/seed_<s>/metrics.csv found")
    return Path(dirs[0]), any(options[f] for f in flags)


def _run(parsed: tuple[Path, bool]) -> None:
    exp_dir, include_unfinished = parsed
    out = report(exp_dir, include_unfinished)
    print((out / "summary.md").read_text())  # its first lines name any unfinished cells
    print((out / "final_scores.md").read_text())
    print(f"report written to {out}")


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, _run)


if __name__ == "__main__":
    sys.exit(main())
