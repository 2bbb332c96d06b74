"""What the daemon needs from a base and a pose source, and in-process plant adapters.

``drivers.kobuki.KobukiBase`` satisfies :class:`Base` structurally; :class:`PlantBase`
and :class:`PlantPoseSource` put a ``drivers.plant.DiffDrivePlant`` behind the same
interfaces for the in-process simulation (``qbotd simulate``), and
:class:`OdometryPoseSource` turns a base's wheel odometry into a pose source.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from drivers.hal import DriveCommand, Pose2D, PoseSample
from drivers.plant import DiffDrivePlant

__all__ = [
    "Base",
    "BaseEvent",
    "BaseHealth",
    "BaseOdometry",
    "OdometryPoseSource",
    "PlantBase",
    "PlantPoseSource",
    "PoseSourceLike",
]


class BaseOdometry(Protocol):
    """Wheel odometry: pose in the odometry frame and cumulative wheel travel."""

    @property
    def pose(self) -> Pose2D: ...

    @property
    def left_m(self) -> float: ...

    @property
    def right_m(self) -> float: ...

    @property
    def stamp_s(self) -> float: ...


class BaseEvent(Protocol):
    """An edge event of the base (bumper_pressed, cliff, wheel_drop, overcurrent, ...)."""

    @property
    def kind(self) -> str: ...

    @property
    def stamp_s(self) -> float: ...

    @property
    def detail(self) -> str: ...


class BaseHealth(Protocol):
    """The link's health as the daemon needs it."""

    @property
    def online(self) -> bool: ...

    @property
    def last_feedback_age_s(self) -> float | None: ...


class Base(Protocol):
    """A drivable base with odometry, events and health (KobukiBase, PlantBase)."""

    def command(self, cmd: DriveCommand) -> None: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...

    def odometry(self) -> BaseOdometry: ...

    def events(self) -> Sequence[BaseEvent]: ...

    def health(self) -> BaseHealth: ...

    def silence(self) -> BaseHealth:
        """online and last_feedback_age_s only: what safety checks every tick, cheaply."""
        ...


class PoseSourceLike(Protocol):
    """A pose source; ``set_reference_angle`` is optional (checked with getattr)."""

    def latest(self) -> PoseSample | None: ...

    def close(self) -> None: ...


@dataclass(frozen=True, slots=True)
class PlantOdometry:
    """Perfect odometry of the plant."""

    pose: Pose2D
    left_m: float
    right_m: float
    stamp_s: float


@dataclass(frozen=True, slots=True)
class PlantEvent:
    """An injected base event."""

    kind: str
    stamp_s: float
    detail: str = ""


@dataclass(frozen=True, slots=True)
class PlantHealth:
    """The plant is always online."""

    online: bool = True
    last_feedback_age_s: float | None = 0.0


_ONLINE = PlantHealth()


class PlantBase:
    """The plant as a base; the caller steps the plant. ``inject(kind)`` fakes a base event."""

    def __init__(self, plant: DiffDrivePlant, clock: Callable[[], float] = time.monotonic) -> None:
        self.plant = plant
        self._clock = clock
        self._pending: list[PlantEvent] = []
        self.commands = 0

    def command(self, cmd: DriveCommand) -> None:
        """Drive the plant's wheels."""
        self.commands += 1
        self.plant.command_body(cmd.v_mps, cmd.omega_radps)

    def stop(self) -> None:
        """Zero both wheels."""
        self.plant.command_wheels(0.0, 0.0)

    def close(self) -> None:
        """Stop."""
        self.stop()

    def odometry(self) -> PlantOdometry:
        """The plant's true pose and wheel travel."""
        s = self.plant.state()
        return PlantOdometry(s.pose, s.left_m, s.right_m, self._clock())

    def inject(self, kind: str, detail: str = "") -> None:
        """Queue a base event as if the sensors had reported it."""
        self._pending.append(PlantEvent(kind, self._clock(), detail))

    def events(self) -> list[PlantEvent]:
        """Drain the injected events."""
        out, self._pending = self._pending, []
        return out

    def health(self) -> PlantHealth:
        """Always online."""
        return _ONLINE

    def silence(self) -> PlantHealth:
        """Always online."""
        return _ONLINE


class PlantPoseSource:
    """The plant's true pose, optionally with seeded Gaussian noise (m, rad), as a pose source."""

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
        theta = self.plant.state().pose.theta_rad
        self._offset_rad = 2.0 * math.pi * round((theta_rad - theta) / (2.0 * math.pi))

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

    def close(self) -> None:
        """Nothing to close."""


class OdometryPoseSource:
    """A base's wheel odometry as the pose, anchored at a known start pose."""

    def __init__(self, base: Base, start: Pose2D) -> None:
        self._base = base
        self._start = start
        self._origin = base.odometry().pose
        self._offset_rad = 0.0

    def set_reference_angle(self, theta_rad: float) -> None:
        """Re-anchor at the start pose, heading on the branch nearest ``theta_rad``."""
        self._origin = self._base.odometry().pose
        self._offset_rad = (
            2.0 * math.pi * round((theta_rad - self._start.theta_rad) / (2.0 * math.pi))
        )

    def latest(self) -> PoseSample | None:
        """Start pose composed with the odometry travelled since the anchor."""
        odo = self._base.odometry()
        o, s = self._origin, self._start
        dx, dy = odo.pose.x_m - o.x_m, odo.pose.y_m - o.y_m
        c, sn = math.cos(s.theta_rad - o.theta_rad), math.sin(s.theta_rad - o.theta_rad)
        pose = Pose2D(
            s.x_m + c * dx - sn * dy,
            s.y_m + sn * dx + c * dy,
            s.theta_rad + (odo.pose.theta_rad - o.theta_rad) + self._offset_rad,
        )
        return PoseSample(pose, odo.stamp_s, odo.stamp_s)

    def close(self) -> None:
        """The base is closed by its owner."""
