"""The in-process simulated robot the config's ``[plant]`` describes: the plant, and the
pose source that measures it with the configured noise and lost frames.

Shared by ``qbotd simulate`` and the service with pose = drive = plant, so every
``[plant]`` key the in-process plant models (all but ``bump_period_s``) acts on both.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable

from drivers.hal import PoseSample
from drivers.plant import DiffDrivePlant, PlantParams
from qbotd.config import Config, PlantSection
from qbotd.runtime.hal import PlantPoseSource

__all__ = ["LossyPoseSource", "plant_from_config", "plant_pose_source"]


def plant_from_config(config: Config) -> PlantParams:
    """The plant the config's ``[plant]`` section (and ``run.wheel_base_m``) describes."""
    p = config.plant
    return PlantParams(
        wheel_base_m=config.run.wheel_base_m,
        forward_speed_scale=p.forward_speed_scale,
        omega_scale=p.omega_scale,
        actuation_latency_s=p.actuation_latency_s,
        start_delay_s=p.start_delay_s,
    )


class LossyPoseSource:
    """A pose source that loses a seeded share of its frames: a lost frame leaves the
    previous sample the newest (its stamp ages), as a frame lost on the wire does.
    Owned by the loop thread (the only caller of ``latest``)."""

    def __init__(self, inner: PlantPoseSource, drop_fraction: float, seed: int) -> None:
        self.inner = inner
        self._drop = drop_fraction
        self._rng = random.Random(seed + 1)  # not the noise's stream
        self._last: PoseSample | None = None

    def set_reference_angle(self, theta_rad: float) -> None:
        """Passed to the plant's source."""
        self.inner.set_reference_angle(theta_rad)

    def latest(self) -> PoseSample | None:
        """The newest sample that was not lost."""
        if self._last is None or self._rng.random() >= self._drop:
            self._last = self.inner.latest()
        return self._last

    def close(self) -> None:
        """Nothing to close."""


def plant_pose_source(
    plant: DiffDrivePlant, p: PlantSection, clock: Callable[[], float] = time.monotonic
) -> PlantPoseSource | LossyPoseSource:
    """The plant measured with ``[plant]``'s noise (position, angle) and lost frames."""
    source = PlantPoseSource(
        plant, noise_m=p.pose_noise_m, noise_rad=p.angle_noise_rad, seed=p.seed, clock=clock
    )
    return LossyPoseSource(source, p.drop_fraction, p.seed) if p.drop_fraction > 0.0 else source
