"""Hardware abstraction, real drivers and protocol-level simulators; knows nothing of qbotd."""

from __future__ import annotations

from drivers import _blas  # noqa: F401  (first: before numpy loads)
from drivers.errors import DeviceTimeoutError, DriverError, FrameError, NotConnectedError
from drivers.hal import (
    Base,
    BaseEvent,
    BaseEventKind,
    BaseHealth,
    DriveCommand,
    DriveSink,
    Odometry,
    Port,
    Pose2D,
    PoseSample,
    PoseSource,
    PoseSourceBase,
)

__all__ = [
    "Base",
    "BaseEvent",
    "BaseEventKind",
    "BaseHealth",
    "DeviceTimeoutError",
    "DriveCommand",
    "DriveSink",
    "DriverError",
    "FrameError",
    "NotConnectedError",
    "Odometry",
    "Port",
    "Pose2D",
    "PoseSample",
    "PoseSource",
    "PoseSourceBase",
]
