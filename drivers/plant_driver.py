"""The in-process plant as a base and a pose source (the ``plant:`` driver).

:class:`PlantBase` and :class:`PlantPoseSource` put a ``drivers.plant.DiffDrivePlant``
behind ``drivers.hal``'s protocols; :class:`LossyPoseSource` loses a seeded share of the
frames. ``qbotd simulate`` steps the plant on a virtual clock itself; the ``plant:``
driver the registry opens advances it to the clock whenever its odometry is read (the
start of every tick). All of it is used by the loop thread only (one owner, no lock).
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable

import numpy as np

from drivers.hal import (
    BaseEvent,
    BaseEventKind,
    BaseHealth,
    DriveCommand,
    Odometry,
    Pose2D,
    PoseSample,
    PoseSourceBase,
    nearest_branch_offset_rad,
)
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.plant_options import PlantOptions

__all__ = [
    "LossyPoseSource",
    "PlantBase",
    "PlantPoseSource",
    "plant_params",
    "plant_pose_source",
]

# The plant has no link: it cannot go silent, and says so.
_HEALTH = BaseHealth(True, True, 0.0, "")


def plant_params(options: PlantOptions, wheel_base_m: float) -> PlantParams:
    """The plant ``options`` describe, with the daemon's wheel base."""
    return PlantParams(
        wheel_base_m=wheel_base_m,
        forward_speed_scale=options.forward_speed_scale,
        omega_scale=options.omega_scale,
        actuation_latency_s=options.actuation_latency_s,
        start_delay_s=options.start_delay_s,
    )


class PlantBase:
    """The plant as a base. ``inject(kind)`` fakes a base event. advance: step the plant to
    ``clock()`` on every odometry read (else the caller steps it)."""

    def __init__(
        self,
        plant: DiffDrivePlant,
        clock: Callable[[], float] = time.monotonic,
        *,
        advance: bool = False,
    ) -> None:
        self.plant = plant
        self._clock = clock
        self._advance = advance
        self._stepped_s: float | None = None
        self._pending: list[BaseEvent] = []
        self.commands = 0

    def command(self, cmd: DriveCommand) -> None:
        """Drive the plant's wheels."""
        self.commands += 1
        self.plant.command_body(cmd.v_mps, cmd.omega_radps)

    def stop(self) -> None:
        """Zero both wheels."""
        self.plant.command_wheels(0.0, 0.0)

    def stopped(self) -> bool:
        """The plant obeys at once."""
        return True

    def close(self) -> None:
        """Stop."""
        self.stop()

    def odometry(self) -> Odometry:
        """The plant's true pose and wheel travel (stepped to now first, with advance)."""
        now = self._clock()
        if self._advance:
            if self._stepped_s is not None and now > self._stepped_s:
                self.plant.step(now - self._stepped_s)
            self._stepped_s = now
        s = self.plant.state()
        return Odometry(s.pose, 0.0, 0.0, s.left_m, s.right_m, now)

    def inject(self, kind: BaseEventKind, detail: str = "") -> None:
        """Queue a base event as if the sensors had reported it."""
        self._pending.append(BaseEvent(BaseEventKind(kind), self._clock(), detail))

    def events(self) -> list[BaseEvent]:
        """Drain the injected events."""
        out, self._pending = self._pending, []
        return out

    def health(self) -> BaseHealth:
        """Always online, never silent."""
        return _HEALTH

    def silence(self) -> BaseHealth:
        """Always online, never silent."""
        return _HEALTH


class PlantPoseSource(PoseSourceBase):
    """The plant's true pose, optionally with seeded Gaussian noise (m, rad)."""

    def __init__(
        self,
        plant: DiffDrivePlant,
        *,
        noise_m: float = 0.0,
        noise_rad: float = 0.0,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.plant = plant
        self._noise_m = noise_m
        self._noise_rad = noise_rad
        self._rng = np.random.default_rng(seed)
        self._clock = clock
        self._offset_rad = 0.0
        self.blind_until_s = -math.inf

    def set_reference_angle(self, theta_rad: float) -> None:
        """Put the heading on the 2 pi branch nearest ``theta_rad``."""
        self._offset_rad = nearest_branch_offset_rad(theta_rad, self.plant.state().pose.theta_rad)

    def latest(self) -> PoseSample | None:
        """The current pose (None while blinded, to simulate a tracking loss)."""
        now = self._clock()
        if now < self.blind_until_s:
            return None
        p = self.plant.state().pose
        x, y, th = p.x_m, p.y_m, p.theta_rad + self._offset_rad
        if self._noise_m > 0.0 or self._noise_rad > 0.0:
            dx, dy, dth = self._rng.normal(0.0, 1.0, 3)
            x, y = x + self._noise_m * dx, y + self._noise_m * dy
            th += self._noise_rad * dth
        return PoseSample(Pose2D(x, y, th), now, now)


class LossyPoseSource(PoseSourceBase):
    """A pose source that loses a seeded share of its frames: a lost frame leaves the
    previous sample the newest (its stamp ages), as a frame lost on the wire does."""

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


def plant_pose_source(
    plant: DiffDrivePlant, options: PlantOptions, clock: Callable[[], float] = time.monotonic
) -> PlantPoseSource | LossyPoseSource:
    """The plant measured with the options' noise (position, angle) and lost frames."""
    source = PlantPoseSource(
        plant,
        noise_m=options.pose_noise_m,
        noise_rad=options.angle_noise_rad,
        seed=options.seed,
        clock=clock,
    )
    if options.drop_fraction > 0.0:
        return LossyPoseSource(source, options.drop_fraction, options.seed)
    return source
