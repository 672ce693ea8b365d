"""Figures and statistics of an experiment: ``python -m erl_sb3.report runs/<experiment>``.

Reads the cells' ``metrics.csv`` (no training), and writes into ``<experiment>/report/``:

* ``training_curves.png``: mean best G per generation +- standard error, one curve per method
  (the paper's Fig. 5);
* ``final_scores.md`` / ``.csv``: per method the final best G's mean, standard error, IQM with a
  stratified-bootstrap 95% CI, % change of the mean versus the baseline and Welch's t-test p-value
  versus the baseline; then the mean of the best-so-far curves (area under the learning curve over
  the generations) and its Welch p-value;
* ``trajectory_<method>.png``: each method's best policy (over its seeds), as in Figs. 6-8;
* with ``evaluate`` in the experiment config: ``heldout.md`` / ``.csv`` and ``heldout.png``, the G
  distribution of every best policy on held-out episodes beside a uniform random policy.

"Best G" at a generation is the best fitness seen so far in that run.
"""

from __future__ import annotations

import csv
import io
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from scipy import stats

from erl_sb3.utils.cli import run_cli
from erl_sb3.utils.io import (
    atomic_save_figure,
    atomic_write_bytes,
    best_so_far,
    curve_score,
    pyplot,
    read_metrics,
)

BOOTSTRAP_RESAMPLES = 2000


def load_curves(exp_dir: Path) -> dict[str, dict[int, np.ndarray]]:
    """{method: {seed: best-so-far G per generation}} from every cell with a metrics.csv."""
    curves: dict[str, dict[int, np.ndarray]] = {}
    for metrics in sorted(exp_dir.glob("*/seed_*/metrics.csv")):
        best = best_so_far(read_metrics(metrics))
        if len(best):
            seed = int(metrics.parent.name.removeprefix("seed_"))
            curves.setdefault(metrics.parent.parent.name, {})[seed] = best
    return curves


def iqm(x: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% (scipy's 25%-trimmed mean)."""
    return float(stats.trim_mean(x, 0.25))


def iqm_ci(x: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """95% percentile-bootstrap CI of the IQM. The bootstrap is stratified by task: with one
    scenario per experiment there is one stratum, so runs are resampled with replacement."""
    if len(x) < 2 or np.all(x == x[0]):
        return float(iqm(x)), float(iqm(x))
    res = stats.bootstrap((x,), iqm, n_resamples=BOOTSTRAP_RESAMPLES, method="percentile",
                          rng=np.random.default_rng(seed), vectorized=False)  # fmt: skip
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def welch_p(x: np.ndarray, y: np.ndarray) -> float:
    """Two-sided Welch's t-test p-value (NaN when it is undefined: fewer than 2 runs or no variance)."""
    if len(x) < 2 or len(y) < 2 or (np.var(x) == 0 and np.var(y) == 0):
        return float("nan")
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def final_table(curves: dict[str, dict[int, np.ndarray]], baseline: str) -> list[dict[str, Any]]:
    """One row per method: statistics of the final best G over its seeds, then the mean over seeds
    of each curve's mean (the normalized area under the learning curve, ``tune objective=mean``)
    with its Welch p-value versus the baseline."""

    def per_seed(objective: str) -> dict[str, np.ndarray]:
        return {
            m: np.array([curve_score(c, objective) for _, c in sorted(s.items())]) for m, s in curves.items()
        }

    finals, areas = per_seed("final"), per_seed("mean")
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
    cols = list(rows[0])
    lines = [f"# {title}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append(
            "| " + " | ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in r.values()) + " |"
        )
    atomic_write_bytes(out.with_suffix(".md"), ("\n".join(lines) + "\n").encode())


def plot_curves(curves: dict[str, dict[int, np.ndarray]], out: Path, title: str) -> None:
    fig, ax = pyplot().subplots(figsize=(7, 4.5), dpi=110)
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


def heldout(exp_dir: Path, curves: dict[str, dict[int, np.ndarray]], spec: dict[str, Any], out: Path) -> None:
    """Every cell's best policy on ``spec['episodes']`` held-out episodes, beside a random policy."""
    from erl_sb3.dqn import MultiHeadDQN
    from erl_sb3.ea import PopulationEvaluator
    from erl_sb3.sim import MOPBSSimulator, make_scenario

    scenario = make_scenario(spec["scenario"])
    sim = MOPBSSimulator(scenario)
    episodes, seed = spec["episodes"], spec["seed"]
    # One batched simulation per method: its seeds share a network shape, but methods may not
    # (experiment=best compares linear heads with the paper's [64, 64] trunk).
    samples: dict[str, np.ndarray] = {}
    for method, seeds in curves.items():
        paths = [exp_dir / method / f"seed_{s}" / "best_policy.zip" for s in sorted(seeds)]
        models = [MultiHeadDQN.load(p) for p in paths if p.exists()]
        if models:
            pop = torch.stack([m.parameters_to_vector() for m in models])
            ev = PopulationEvaluator(sim, models[0].q_net).evaluate(
                pop, episodes, torch.Generator().manual_seed(seed)
            )
            samples[method] = ev.episode_fitness.numpy().ravel()
    rnd = _random_on_heldout(sim, episodes, seed)
    samples["random_policy"] = rnd
    rows = [{"method": m, "episodes": len(x), "mean": float(x.mean()), "std": float(x.std()),
             "q10": float(np.quantile(x, 0.1)), "median": float(np.median(x)), "q90": float(np.quantile(x, 0.9)),
             "minus_random": float(x.mean() - rnd.mean())} for m, x in samples.items()]  # fmt: skip
    _write_table(
        rows, out / "heldout", f"Held-out evaluation on {spec['scenario']} ({episodes} episodes per policy)"
    )
    fig, ax = pyplot().subplots(figsize=(7, 4.5), dpi=110)
    bins = np.arange(-0.5, scenario.max_global_reward + 1.5)
    for m, x in samples.items():
        ax.hist(x, bins=bins, alpha=0.45, density=True, label=m)
    ax.set_xlabel("G")
    ax.set_ylabel("fraction of episodes")
    ax.legend()
    fig.tight_layout()
    atomic_save_figure(fig, out / "heldout.png")


def _random_on_heldout(sim, episodes: int, seed: int) -> np.ndarray:
    """G of a uniform random policy on the same held-out task draws (the same generator stream)."""
    from erl_sb3.sim.scripted import RandomPolicy, run_policy

    final, _ = run_policy(sim, RandomPolicy(sim, seed=seed), episodes, seed=seed)
    return sim.global_reward(final).numpy()


def report(exp_dir: str | Path) -> Path:
    """Write the report of the experiment in ``exp_dir``; returns the report folder."""
    from erl_sb3.utils.runs import draw_policy

    exp_dir = Path(exp_dir)
    cfg_path = exp_dir / "experiment.yaml"
    cfg = yaml.safe_load(cfg_path.read_text()) if cfg_path.exists() else {}
    curves = load_curves(exp_dir)
    if not curves:
        raise FileNotFoundError(f"{exp_dir}: no <method>/seed_<s>/metrics.csv found")
    baseline = cfg.get("baseline", "ea_only")
    out = exp_dir / "report"
    out.mkdir(exist_ok=True)
    name = cfg.get("name", exp_dir.name)
    plot_curves(curves, out / "training_curves.png", f"{name}: best G per generation")
    _write_table(
        final_table(curves, baseline), out / "final_scores", f"{name}: final best G (baseline {baseline})"
    )
    from erl_sb3.dqn import MultiHeadDQN
    from erl_sb3.ea import PopulationEvaluator
    from erl_sb3.sim import MOPBSSimulator, make_scenario

    for method, seeds in curves.items():
        path = best_cell(exp_dir, method, seeds)
        if path is None:
            continue
        model = MultiHeadDQN.load(path)
        sim = MOPBSSimulator(make_scenario(model.mopbs_scenario))
        draw_policy(
            PopulationEvaluator(sim, model.q_net),
            model.parameters_to_vector(),
            out / f"trajectory_{method}.png",
            0,
        )
    if cfg.get("evaluate"):
        heldout(exp_dir, curves, cfg["evaluate"], out)
    return out


def _parse(argv: list[str]) -> Path:
    if len(argv) != 1:
        raise ValueError("usage: python -m erl_sb3.report runs/<experiment>")
    if not load_curves(Path(argv[0])):
        raise FileNotFoundError(f"{argv[0]}: no <method>/seed_<s>/metrics.csv found")
    return Path(argv[0])


def _run(exp_dir: Path) -> None:
    out = report(exp_dir)
    print((out / "final_scores.md").read_text())
    print(f"report written to {out}")


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(__doc__, argv, _parse, _run)


if __name__ == "__main__":
    sys.exit(main())
