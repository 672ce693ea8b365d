"""VMAS (proroklab's Vectorized Multi-Agent Simulator) as a domain: the extra ``vmas``."""

from erl_sb3.domains.vmas.domain import VMASDomain, VMASDraw, VMASState, scenario_config, scenario_names

__all__ = ["VMASDomain", "VMASDraw", "VMASState", "scenario_config", "scenario_names"]
