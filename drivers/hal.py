"""The hardware abstraction: the base, the pose source, and the values that cross them.

The daemon knows drivers only through these protocols (and builds them only through
``drivers.registry``). Drivers match them structurally; :class:`PoseSourceBase` gives a
pose source the defaults it may not need to write. Everything is SI: metres, radians,
seconds; stamps come from ``time.monotonic()``.

A base (:class:`Base`) takes body-velocity commands and reports its odometry, its edge
events (typed by :class:`BaseEventKind`, drained) and its health. A base that cannot go
silent (the in-process plant) says so through its health: a feedback age of zero, so
the daemon applies every check to every base the same way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol, runtime_checkable

__all__ = [
    "Base",
    "BaseEvent",
    "BaseEventKind",
    "BaseHealth",
    "DriveCommand",
    "DriveSink",
    "Odometry",
    "Port",
    "Pose2D",
    "PoseSample",
    "PoseSource",
    "PoseSourceBase",
    "nearest_branch_offset_rad",
]


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A planar pose in the world ground frame (REP-103: x forward, y left, z up)."""

    x_m: float
    y_m: float
    theta_rad: float


@dataclass(frozen=True, slots=True)
class PoseSample:
    """A pose with its timing.

    ``stamp_s`` is the monotonic time at which the pose was true (receive time minus the
    estimated latency); ``received_s`` is when the host got it. ``age_s`` of a sample at
    time ``now`` is ``now - stamp_s``.
    """

    pose_in_world: Pose2D
    stamp_s: float
    received_s: float
    frame: int = 0


@dataclass(frozen=True, slots=True)
class DriveCommand:
    """A body-velocity command: forward speed of the axle centre and turn rate."""

    v_mps: float
    omega_radps: float


@dataclass(frozen=True, slots=True)
class Odometry:
    """Dead-reckoned state of a base in its odometry frame.

    pose: theta_rad continuous; v_mps, omega_radps: body rates over the last reading;
    left_m, right_m: cumulative signed wheel travel; stamp_s: host monotonic time.
    """

    pose: Pose2D
    v_mps: float
    omega_radps: float
    left_m: float
    right_m: float
    stamp_s: float


class BaseEventKind(StrEnum):
    """What a base reports as an edge event; the value names the event on the outputs
    (``base_<value>``). OTHER is any event a driver has no kind for (its detail says)."""

    BUMPER_PRESSED = "bumper_pressed"
    BUMPER_RELEASED = "bumper_released"
    CLIFF = "cliff"
    WHEEL_DROP = "wheel_drop"
    BUTTON = "button"
    CHARGER = "charger"
    BATTERY_LOW = "battery_low"
    BATTERY_CRITICAL = "battery_critical"
    OVERCURRENT = "overcurrent"
    ONLINE = "online"
    OFFLINE = "offline"
    OTHER = "other"


@dataclass(frozen=True, slots=True)
class BaseEvent:
    """kind: what happened; stamp_s: host monotonic time; detail: e.g. "left" or
    "centre detected"."""

    kind: BaseEventKind
    stamp_s: float
    detail: str = ""


@dataclass(frozen=True, slots=True)
class BaseHealth:
    """The base's link as the daemon needs it.

    online: the base answers (valid feedback within its silence limit); connected: the
    link (port, socket) is open; last_feedback_age_s: how long the base has been silent,
    None before it ever answered (0.0 for a base that cannot go silent); reason: why it
    is not healthy, "" when it is. Drivers may hand out a subclass with more.
    """

    online: bool
    connected: bool
    last_feedback_age_s: float | None
    reason: str


@runtime_checkable
class Port(Protocol):
    """A byte stream, as pyserial's ``Serial`` (``serial_for_url``) provides."""

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...

    def close(self) -> None: ...


class DriveSink(Protocol):
    """Anything that executes body-velocity commands."""

    def command(self, cmd: DriveCommand) -> None: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...


class Base(DriveSink, Protocol):
    """A drivable base with odometry, events and health. No call may block the caller:
    the loop thread calls every one of them on every tick."""

    def odometry(self) -> Odometry:
        """The newest odometry (a snapshot)."""
        ...

    def events(self) -> Sequence[BaseEvent]:
        """The edge events since the last call, oldest first (drained)."""
        ...

    def health(self) -> BaseHealth:
        """The whole health, for status and the start check (may be a richer subclass)."""
        ...

    def silence(self) -> BaseHealth:
        """The same health, as cheaply as the driver can: what safety checks every tick."""
        ...

    def stopped(self) -> bool:
        """True once the base is known at rest after the last stop (at once for a base
        that obeys at once)."""
        ...


class PoseSource(Protocol):
    """Anything that yields the newest valid pose of the robot, or None.

    set_reference_angle: the next heading is unwrapped onto the 2 pi branch nearest the
    angle (called before each run with the trajectory's start heading). untracked_reason:
    why there is no pose now, one line (not called every tick). first_pose_timeout_s: how
    long the service waits for a first pose at start-up (0: forever). frame_rotation_rad:
    the turn of the source's frame against the world's ground frame (pose = R(turn) ground;
    0 for most sources), so poses can be given back in the world frame.
    """

    first_pose_timeout_s: float

    @property
    def frame_rotation_rad(self) -> float: ...

    def latest(self) -> PoseSample | None: ...

    def set_reference_angle(self, theta_rad: float) -> None: ...

    def untracked_reason(self) -> str: ...

    def close(self) -> None: ...


class PoseSourceBase:
    """Defaults for a pose source: no unwrapping to prime, no diagnosis, no start-up limit."""

    first_pose_timeout_s: float = 0.0
    frame_rotation_rad: float = 0.0

    def set_reference_angle(self, theta_rad: float) -> None:
        """Nothing to prime: the source's headings are already continuous."""

    def untracked_reason(self) -> str:
        """The source gives no diagnosis of its own."""
        return "the pose source has no pose"

    def close(self) -> None:
        """Nothing to close."""


def nearest_branch_offset_rad(reference_rad: float, theta_rad: float) -> float:
    """The multiple of 2 pi that puts ``theta_rad`` nearest ``reference_rad``."""
    return 2.0 * math.pi * round((reference_rad - theta_rad) / (2.0 * math.pi))
