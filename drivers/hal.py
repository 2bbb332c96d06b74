"""The hardware abstraction: small structural interfaces and the values that cross them.

Real drivers and simulators match these protocols structurally; there is no shared base
class with logic. Everything is SI: metres, radians, seconds; stamps come from
``time.monotonic()``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

__all__ = ["DriveCommand", "DriveSink", "Port", "Pose2D", "PoseSample", "PoseSource"]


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


@runtime_checkable
class Port(Protocol):
    """A byte stream, as pyserial's ``Serial`` (``serial_for_url``) provides."""

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...

    def close(self) -> None: ...


class PoseSource(Protocol):
    """Anything that yields the newest valid pose of the robot, or None."""

    def latest(self) -> PoseSample | None: ...

    def close(self) -> None: ...


class DriveSink(Protocol):
    """Anything that executes body-velocity commands."""

    def command(self, cmd: DriveCommand) -> None: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...
