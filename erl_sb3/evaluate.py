"""Evaluate a saved policy: ``python -m erl_sb3.evaluate <run dir or zip> [scenario=random] [episodes=100]``.

Prints G statistics over the episodes (one batched simulation) and writes a trajectory picture.
The scenario defaults to the one the policy was trained on (saved in its zip). A hand-written
reference policy is scored the same way: ``python -m erl_sb3.evaluate scripted:relay scenario=scale``
(``scripted:random``, the uniform random walk; ``scripted:nearest``, the nearest-task chain;
``scripted:relay``, the relay chain; default scenario: paper).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from erl_sb3.config import check_integer, compose, config_help, to_yaml
from erl_sb3.dqn.weights import load_policy, zip_settings
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.envs import MOPBSEnv
from erl_sb3.runs import draw_policy, resolve_device
from erl_sb3.sim import MOPBSSimulator, Scenario, make_scenario
from erl_sb3.sim.render import save_trajectory, trajectory_arrays
from erl_sb3.sim.scripted import make_policy, run_policy
from erl_sb3.utils.cli import run_cli


def policy_path(target: str | Path) -> Path:
    path = Path(target)
    if path.is_dir():
        path = path / "best_policy.zip"
    if not path.exists():
        raise FileNotFoundError(f"{target}: no policy zip there (expected a run directory or a .zip)")
    return path


def evaluate_run(target: str | Path, cfg: dict[str, Any]) -> dict[str, float]:
    """G statistics of the policy at ``target`` over ``cfg['episodes']`` episodes."""
    for key, low in (("episodes", 1), ("seed", 0)):
        check_integer(key, cfg[key], low)
    device = resolve_device(cfg["device"])
    path = policy_path(target)
    # The zip's own scenario gives the network's spaces; the one evaluated on may differ.
    own = zip_settings(path).get("mopbs_scenario", cfg["scenario"] or "paper")
    model = load_policy(path, env=MOPBSEnv(scenario=own), device=device)
    scenario = make_scenario(cfg["scenario"] if cfg["scenario"] is not None else own)
    obs_dim = model.observation_space.shape[0]
    if scenario.obs_dim != obs_dim or scenario.n_agents != len(model.action_space.nvec):
        raise ValueError(
            f"the policy at {path} takes {obs_dim} observations for {len(model.action_space.nvec)} agents; "
            f"the scenario gives {scenario.obs_dim} for {scenario.n_agents}: pick a scenario with the same "
            "agents and observation switches"
        )
    sim = MOPBSSimulator(scenario, device=device)
    evaluator = PopulationEvaluator(sim, model.q_net)
    vector = model.parameters_to_vector()[None]
    ev = evaluator.evaluate(vector, cfg["episodes"], torch.Generator().manual_seed(cfg["seed"]))
    stats = _stats(ev.episode_fitness[0], float(ev.tasks[0]), float(ev.agents_alive[0]), scenario)
    out = Path(cfg["output"]) if cfg["output"] else path.with_name(f"{path.stem}_eval.png")
    draw_policy(evaluator, vector[0], out, cfg["seed"])
    return {**stats, "picture": str(out)}


def evaluate_scripted(name: str, cfg: dict[str, Any]) -> dict[str, float]:
    """G statistics of the hand-written policy ``scripted:<name>`` over ``cfg['episodes']``
    episodes of ``cfg['scenario']`` (default: paper), and a picture of the first."""
    for key, low in (("episodes", 1), ("seed", 0)):
        check_integer(key, cfg[key], low)
    scenario = make_scenario(cfg["scenario"] if cfg["scenario"] is not None else "paper")
    sim = MOPBSSimulator(scenario, device=resolve_device(cfg["device"]))
    policy = make_policy(name, sim, cfg["seed"])
    final, history = run_policy(sim, policy, cfg["episodes"], seed=cfg["seed"])
    g = sim.global_reward(final).float().cpu()
    stats = _stats(
        g, float(final.done_tasks.sum(-1).float().mean()), float(final.alive.sum(-1).float().mean()), scenario
    )
    out = Path(cfg["output"]) if cfg["output"] else Path(f"scripted_{name}_eval.png")
    save_trajectory(out, scenario, **trajectory_arrays(history))
    return {**stats, "picture": str(out)}


def _stats(g: torch.Tensor, tasks: float, alive: float, scenario: Scenario) -> dict[str, float]:
    """What evaluate prints of the episodes' G (E,), their mean tasks done and agents connected."""
    return {
        "episodes": len(g),
        "G_mean": float(g.mean()),
        "G_std": float(g.std()) if len(g) > 1 else 0.0,
        "G_min": float(g.min()),
        "G_max": float(g.max()),
        "tasks_mean": tasks,
        "alive_mean": alive,
        "max_G": float(scenario.max_global_reward),
    }


def _parse(argv: list[str]) -> dict[str, float]:
    if not argv or "=" in argv[0]:
        raise ValueError(
            "usage: python -m erl_sb3.evaluate <run dir, zip or scripted:random|nearest|relay> "
            "[scenario=NAME] [episodes=N] [seed=S]"
        )
    # Evaluating is cheap and its failures (no zip, a scenario the policy cannot read) are the user's.
    cfg = compose(argv[1:], entry="evaluate")
    if argv[0].startswith("scripted:"):
        return evaluate_scripted(argv[0].removeprefix("scripted:"), cfg)
    return evaluate_run(argv[0], cfg)


def main(argv: Sequence[str] | None = None) -> int:
    show = lambda stats: print(to_yaml(stats).rstrip("\n"))  # noqa: E731
    return run_cli(__doc__, argv, _parse, show, options=lambda: config_help("evaluate", ["scenario"]))


if __name__ == "__main__":
    sys.exit(main())
