"""Hardware abstraction, real drivers and protocol-level simulators; knows nothing of qbotd."""

from __future__ import annotations

from drivers.errors import DeviceTimeoutError, DriverError, FrameError, NotConnectedError
from drivers.hal import DriveCommand, DriveSink, Port, Pose2D, PoseSample, PoseSource

__all__ = [
    "DeviceTimeoutError",
    "DriveCommand",
    "DriveSink",
    "DriverError",
    "FrameError",
    "NotConnectedError",
    "Port",
    "Pose2D",
    "PoseSample",
    "PoseSource",
]
