"""The in-process simulated robot the config's ``[plant]`` describes, for ``qbotd simulate``,
the basin and the benchmarks (which step the plant on their own clock): the plant, and the
pose source that measures it with the configured noise and lost frames.

The service reaches the same plant through the ``plant:`` driver (drivers.builtin.plant),
so every ``[plant]`` key the in-process plant models (all but ``bump_period_s``) acts on both.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from drivers.plant import DiffDrivePlant, PlantParams
from drivers.plant_driver import LossyPoseSource, PlantPoseSource, plant_params
from drivers.plant_driver import plant_pose_source as _plant_pose_source
from qbotd.config import Config, PlantSection

__all__ = ["LossyPoseSource", "plant_from_config", "plant_pose_source"]


def plant_from_config(config: Config) -> PlantParams:
    """The plant the config's ``[plant]`` section (and ``run.wheel_base_m``) describes."""
    return plant_params(config.plant, config.run.wheel_base_m)


def plant_pose_source(
    plant: DiffDrivePlant, p: PlantSection, clock: Callable[[], float] = time.monotonic
) -> PlantPoseSource | LossyPoseSource:
    """The plant measured with ``[plant]``'s noise (position, angle) and lost frames."""
    return _plant_pose_source(plant, p, clock)
