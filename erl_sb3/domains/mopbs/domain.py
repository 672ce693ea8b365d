"""MOP-BS as a domain to train on: the simulator (:class:`~erl_sb3.domains.mopbs.core.MOPBSSimulator`) with
what the trainer builds from it, which is MOP-BS's own: its Gymnasium env, the random-plan start
(``ea.init=homing``) and the hold-position control, the archives' cells (done tasks x agents
alive) and Go-Explore's archive of states."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import torch

from erl_sb3.domains.mopbs.core import MOPBSSimulator, MOPBSState
from erl_sb3.domains.mopbs.envs import MOPBSEnv
from erl_sb3.domains.mopbs.homing import HomingError, homing_vector, observed_points, random_homing
from erl_sb3.domains.mopbs.render import save_trajectory, trajectory_arrays
from erl_sb3.domains.mopbs.scripted import reference_scores
from erl_sb3.domains.mopbs.state_archive import StateArchive, archive_dims, measures


class MOPBSDomain(MOPBSSimulator):
    """The ``mopbs`` domain (:func:`erl_sb3.domains.make_domain`)."""

    def make_env(self, reward: Any = None) -> gym.Env:
        return MOPBSEnv(scenario=self.scenario, reward=reward, device=self.device)

    def references(self) -> dict[str, float]:
        return reference_scores(self.scenario)

    def save_picture(self, path: Any, history: list[MOPBSState], row: int = 0) -> Path:
        return save_trajectory(path, self.scenario, **trajectory_arrays(history, row))

    def initial_population(self, model: Any, k: int, init: str, generator: torch.Generator) -> torch.Tensor:
        """Random plans (``init=homing``): every agent homing on a random point within the tasks'
        reach, or following an observed task."""
        if init != "homing":
            raise self.unsupported(f"ea.init={init}", "choose default or homing")
        try:
            reach = self.scenario.task_reach / self.scenario.obs_scale
            return random_homing(model, k, reach, generator, observed_points(self.scenario))
        except HomingError as e:
            raise HomingError(
                f"ea.init=homing cannot build this network: {e} (or use ea.init=default)"
            ) from e

    def hold_position(self, model: Any) -> torch.Tensor:
        """Every agent homing on the base (observation units: relative to it)."""
        return homing_vector(model, torch.zeros(self.n_agents, 2))

    def archive_cells(self, final: MOPBSState, k: int, episodes: int) -> Any:
        return measures(final, k, episodes)

    def archive_dims(self) -> tuple[int, int]:
        return archive_dims(self.n_tasks, self.n_agents)

    def state_archive(self) -> Any:
        return StateArchive(self.n_tasks, self.n_agents)
