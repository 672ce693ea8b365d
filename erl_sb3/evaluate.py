"""Evaluate a saved policy: ``python -m erl_sb3.evaluate <run dir or zip> [scenario=random] [episodes=100]``.

Prints fitness statistics (MOP-BS: G) over the episodes (one batched simulation) and writes a
trajectory picture. The domain and scenario default to those the policy was trained on (saved in
its zip). A hand-written
reference policy is scored the same way: ``python -m erl_sb3.evaluate scripted:relay scenario=scale``
(``scripted:random``, the uniform random walk; ``scripted:nearest``, the nearest-task chain;
``scripted:relay``, the relay chain; ``scripted:chain``, relay chains for any N and layout;
default scenario: paper).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from erl_sb3.config import check_integer, compose, config_help, to_yaml
from erl_sb3.domains import make_domain, saved_domain
from erl_sb3.domains.mopbs import MOPBSSimulator, Scenario, make_scenario
from erl_sb3.domains.mopbs.render import save_trajectory, trajectory_arrays
from erl_sb3.domains.mopbs.scripted import make_policy, run_policy
from erl_sb3.dqn.weights import load_policy, zip_settings
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.runs import draw_policy, resolve_device
from erl_sb3.utils.cli import run_cli


def policy_path(target: str | Path) -> Path:
    path = Path(target)
    if path.is_dir():
        path = path / "best_policy.zip"
    if not path.exists():
        raise FileNotFoundError(f"{target}: no policy zip there (expected a run directory or a .zip)")
    return path


def evaluate_run(target: str | Path, cfg: dict[str, Any]) -> dict[str, float]:
    """Fitness statistics of the policy at ``target`` over ``cfg['episodes']`` episodes of its
    domain (its own scenario, or ``cfg['scenario']``)."""
    for key, low in (("episodes", 1), ("seed", 0)):
        check_integer(key, cfg[key], low)
    device = resolve_device(cfg["device"])
    path = policy_path(target)
    # The zip's own domain gives the network's spaces; the scenario evaluated on may differ.
    own = saved_domain(zip_settings(path)) or {"domain": "mopbs", "scenario": cfg["scenario"] or "paper"}
    if cfg.get("domain") not in (None, own["domain"]):
        raise ValueError(
            f"the policy at {path} is a {own['domain']} policy: it cannot run on domain={cfg['domain']}"
        )
    model = load_policy(path, env=make_domain(own).make_env(), device=device)
    domain = make_domain(
        {**own, **({"scenario": cfg["scenario"]} if cfg["scenario"] is not None else {})}, device
    )
    obs_dim, n_agents = model.observation_space.shape[0], model.population_net.n_agents
    if domain.obs_dim != obs_dim or domain.n_agents != n_agents:
        raise ValueError(
            f"the policy at {path} takes {obs_dim} observations for {n_agents} agents; the scenario gives "
            f"{domain.obs_dim} for {domain.n_agents}: pick a scenario with the same agents and observation"
            + (" switches" if domain.name == "mopbs" else "")
        )
    evaluator = PopulationEvaluator(domain, model.population_net)
    vector = model.parameters_to_vector()[None]
    ev = evaluator.evaluate(vector, cfg["episodes"], torch.Generator().manual_seed(cfg["seed"]))
    means = {name: float(ev.score(name)[0]) for name in domain.champion_scores}
    stats = _stats(ev.episode_fitness[0], means, domain.score_names[0], getattr(domain, "scenario", None))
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
    means = {
        "tasks": float(final.done_tasks.sum(-1).float().mean()),
        "alive": float(final.alive.sum(-1).float().mean()),
    }
    stats = _stats(g, means, "G", scenario)
    out = Path(cfg["output"]) if cfg["output"] else Path(f"scripted_{name}_eval.png")
    save_trajectory(out, scenario, **trajectory_arrays(history))
    return {**stats, "picture": str(out)}


def _stats(g: torch.Tensor, means: dict[str, float], name: str, scenario: Any = None) -> dict[str, float]:
    """What evaluate prints of the episodes' fitness ``g`` (E,) (MOP-BS: ``G``) and the other scores'
    means (MOP-BS: tasks done, agents connected), and MOP-BS's maximum G."""
    return {
        "episodes": len(g),
        f"{name}_mean": float(g.mean()),
        f"{name}_std": float(g.std()) if len(g) > 1 else 0.0,
        f"{name}_min": float(g.min()),
        f"{name}_max": float(g.max()),
        **{f"{k}_mean": v for k, v in means.items()},
        **({"max_G": float(scenario.max_global_reward)} if isinstance(scenario, Scenario) else {}),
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
