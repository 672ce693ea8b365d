"""The batched MOP-BS simulator and its scenarios."""

from erl_sb3.sim.core import N_ACTIONS, MOPBSSimulator, MOPBSState, distances, reachable
from erl_sb3.sim.scenario import Current, RandomTasks, Scenario, make_scenario

__all__ = [
    "N_ACTIONS",
    "Current",
    "MOPBSSimulator",
    "MOPBSState",
    "RandomTasks",
    "Scenario",
    "make_scenario",
    "reachable",
    "distances",
]
