"""What every run directory needs, for MERL and the RL-only baseline alike: the device, the learner
built from the ``dqn`` (or, for continuous actions, ``td3``) config, the metrics columns, the best policy's
zip and its picture."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import torch

from erl_sb3.config import ConfigError, check_keys
from erl_sb3.domains import Domain, DomainError, make_domain, tag_model
from erl_sb3.dqn import MultiHeadDQN
from erl_sb3.dqn.multihead_dqn import SETTING_RULES
from erl_sb3.ea import PopulationEvaluator
from erl_sb3.rewards import RewardFunction
from erl_sb3.td3 import MultiHeadTD3
from erl_sb3.td3.multihead_td3 import TD3_SETTING_RULES
from erl_sb3.utils.io import atomic_open

DQN_KEYS = [
    "net_arch", "head_arch", "heading", "learning_rate", "gamma", "batch_size", "gradient_steps", "buffer_size",
    "target_update_interval", "tau", "loss", "max_grad_norm", "train_trunk", "double_q", "replay_ratio", "dueling",
    "compile", "decentralized",
]  # fmt: skip
#: Train keys a resumed run may change: how far and how it runs, not what it is. (A different
#: ``threads`` could change reductions, so it is not one: a run resumes exactly.)
RESUME_KEYS = {"resume", "generations", "max_seconds", "stop_at_fitness", "progress", "log_interval", "checkpoint_every", "checkpoint",
               "device", "print_config"}  # fmt: skip


def _layers(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(w, int) and not isinstance(w, bool) and w > 0 for w in v)


def _number(low: float, high: float = math.inf, low_open: bool = False, integer: bool = False) -> Any:
    def ok(v: Any) -> bool:
        if isinstance(v, bool) or not isinstance(v, int | float) or (integer and not isinstance(v, int)):
            return False
        return math.isfinite(v) and (v > low if low_open else v >= low) and v <= high

    return ok


#: What each ``dqn`` key accepts, checked before a run writes anything (SB3 itself would train on
#: with a loss of 0 or NaN, or fail mid-run).
DQN_RULES: dict[str, tuple[Any, str]] = {
    "net_arch": (_layers, "a list of positive layer widths, e.g. [64, 64] or []"),
    "head_arch": (_layers, "a list of positive layer widths, e.g. [] or [32]"),
    "heading": (lambda v: isinstance(v, bool), "true or false"),
    "learning_rate": (_number(0.0, low_open=True), "a number > 0"),
    "gamma": (_number(0.0, 1.0), "a number in [0, 1]"),
    "batch_size": (_number(1, integer=True), "an integer >= 1"),
    "gradient_steps": (_number(0, integer=True), "an integer >= 0"),
    "buffer_size": (_number(1, integer=True), "an integer >= 1"),
    "target_update_interval": (_number(1, integer=True), "an integer >= 1 (gradient steps)"),
    "tau": (_number(0.0, 1.0, low_open=True), "a number in (0, 1]"),
    "max_grad_norm": (_number(0.0, low_open=True), "a number > 0"),
    "train_trunk": (lambda v: isinstance(v, bool), "true or false"),
    "dueling": (lambda v: isinstance(v, bool), "true or false"),
    "decentralized": (lambda v: isinstance(v, bool), "true or false"),
    **SETTING_RULES,  # loss, double_q, replay_ratio, compile: the model's own rules
}


#: What each ``td3`` key accepts: the keys it shares with ``dqn`` by the same rule, and TD3's own.
TD3_RULES: dict[str, tuple[Any, str]] = {
    **{key: DQN_RULES[key] for key in ("net_arch", "head_arch", "learning_rate", "gamma", "batch_size",
                                       "gradient_steps", "buffer_size", "tau", "train_trunk", "decentralized")},
    "critic_arch": DQN_RULES["net_arch"],
    **TD3_SETTING_RULES,  # loss, replay_ratio, policy_delay, target noise: the model's own rules
}  # fmt: skip


def check_dqn(d: dict[str, Any], section: str = "dqn") -> None:
    """Raise a ConfigError naming the first ``dqn`` (or ``td3``) key whose value is invalid, and
    what is valid."""
    rules = TD3_RULES if section == "td3" else DQN_RULES
    check_keys(section, d, list(rules))
    for key, (ok, valid) in rules.items():
        if not ok(d[key]):
            raise ConfigError(f"{section}.{key}={d[key]!r} is invalid: expected {valid}")


def resolve_device(device: str) -> str:
    """``auto`` -> cuda when present, else cpu; a CUDA device that is not there is an error."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    try:
        torch.device(device)
    except (RuntimeError, TypeError) as e:
        raise ConfigError(f"device={device!r} is invalid: use cpu, cuda, cuda:N or auto") from e
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device={device!r}: no CUDA device is available here (use cpu or auto)")
    return device


def make_model(
    cfg: dict[str, Any],
    domain: Domain,
    reward: RewardFunction,
    device: str,
    env: Any = None,
    **extra: Any,
) -> MultiHeadDQN | MultiHeadTD3:
    """The MultiHeadDQN learner for ``cfg['dqn']`` on the domain's spaces (on a domain of
    continuous actions the MultiHeadTD3 of ``cfg['td3']``: :func:`make_td3`). MERL drives it by
    ``train(gradient_steps, batch_size)`` alone (no exploration, no warm-up); ``extra`` replaces any
    argument (the RL-only baseline sets its exploration, train frequency and ``train_trunk`` there)."""
    if domain.continuous:
        return make_td3(cfg, domain, reward, device, env, **extra)
    d = cfg["dqn"]
    check_dqn(d)
    # decentralized only where set: a joint-observation zip's policy_kwargs stay as they were
    kwargs = dict(
        learning_rate=d["learning_rate"], buffer_size=d["buffer_size"], batch_size=d["batch_size"],
        gradient_steps=d["gradient_steps"], gamma=d["gamma"], tau=d["tau"],
        target_update_interval=d["target_update_interval"], max_grad_norm=d["max_grad_norm"], loss=d["loss"],
        train_trunk=d["train_trunk"], double_q=d["double_q"], replay_ratio=d["replay_ratio"], compile=d["compile"],
        learning_starts=0, exploration_initial_eps=0.0, exploration_final_eps=0.0,
        policy_kwargs={"net_arch": list(d["net_arch"]), "head_arch": list(d["head_arch"]), "heading": d["heading"],
                       "dueling": d["dueling"], **({"decentralized": True} if d["decentralized"] else {})},
        seed=cfg["seed"], device=device,
    )  # fmt: skip
    env = env if env is not None else domain.make_env(reward)
    model = MultiHeadDQN("MlpPolicy", env, **{**kwargs, **extra})
    tag_model(model, domain)  # saved in every zip, so a policy knows its domain
    return model


def make_td3(
    cfg: dict[str, Any], domain: Domain, reward: RewardFunction, device: str, env: Any = None, **extra: Any
) -> MultiHeadTD3:
    """The MultiHeadTD3 learner for ``cfg['td3']`` on a continuous domain (headings, or a box of
    ``domain.action_size`` values per agent), driven by MERL as the DQN is (``train`` alone: no
    exploration noise, no warm-up)."""
    d = cfg["td3"]
    check_dqn(d, "td3")
    kwargs = dict(
        learning_rate=d["learning_rate"], buffer_size=d["buffer_size"], batch_size=d["batch_size"],
        gradient_steps=d["gradient_steps"], gamma=d["gamma"], tau=d["tau"], loss=d["loss"],
        train_trunk=d["train_trunk"], replay_ratio=d["replay_ratio"], policy_delay=d["policy_delay"],
        target_policy_noise=d["target_policy_noise"], target_noise_clip=d["target_noise_clip"], learning_starts=0,
        policy_kwargs={"net_arch": {"pi": list(d["net_arch"]), "qf": list(d["critic_arch"])},
                       "head_arch": list(d["head_arch"]), "decentralized": d["decentralized"],
                       **({"action_size": domain.action_size} if domain.action_size is not None else {})},
        seed=cfg["seed"], device=device,
    )  # fmt: skip
    env = env if env is not None else domain.make_env(reward)
    model = MultiHeadTD3("MlpPolicy", env, **{**kwargs, **extra})
    tag_model(model, domain)
    return model


def make_domain_of(cfg: dict[str, Any], device: str = "cpu") -> Domain:
    """The domain a composed config names: ``domain`` with its ``scenario``; a bad one is a
    ConfigError naming it."""
    try:
        return make_domain(
            {"domain": cfg.get("domain") or "mopbs", "scenario": cfg["scenario"]}, device=device
        )
    except (DomainError, TypeError) as e:
        raise ConfigError(f"domain={cfg.get('domain')}: {e}") from None


def save_policy(model: MultiHeadDQN, path: Path) -> None:
    """``model`` as an SB3 zip without its replay buffer, written atomically."""
    with atomic_open(path) as f:
        model.save(f, exclude=["replay_buffer"])


def draw_policy(evaluator: PopulationEvaluator, vector: torch.Tensor, path: Path, seed: int) -> float:
    """Trajectory PNG of one greedy episode of ``vector`` (the domain's picture); returns its fitness."""
    ev = evaluator.evaluate(vector[None], 1, torch.Generator().manual_seed(seed), keep_history=True)
    evaluator.sim.save_picture(path, ev.history)
    return float(ev.fitness[0])
