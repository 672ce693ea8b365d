"""The MOP-BS domain: the batched simulator (:mod:`.core`), its scenarios, kernels, scripted
references, pictures, envs (:mod:`.envs`) and what the trainer builds from it (:mod:`.domain`)."""

from erl_sb3.domains.mopbs.core import N_ACTIONS, MOPBSSimulator, MOPBSState, distances, reachable
from erl_sb3.domains.mopbs.scenario import Current, RandomTasks, Scenario, make_scenario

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
