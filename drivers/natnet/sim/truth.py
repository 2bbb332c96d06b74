"""Where the simulated Motive server gets the true pose, and how it becomes Motive's Y-up pose."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from drivers.hal import Pose2D
from drivers.natnet.wire import Quat, Vec3
from drivers.plant import DiffDrivePlant

__all__ = ["CircleTruth", "TimedTruth", "TruthSource", "motive_pose", "sample_truth"]


@runtime_checkable
class TimedTruth(Protocol):
    """A truth that knows the pose at any simulated time (seconds since the server started)."""

    def pose_at(self, t_s: float) -> Pose2D: ...


TruthSource = Callable[[], Pose2D] | DiffDrivePlant | TimedTruth


@dataclass(frozen=True, slots=True)
class CircleTruth:
    """The nominal circle of DESIGN section 1: counter-clockwise, from (r, 0) at t = 0.

    theta = pi/2 + omega t, unbounded (the wire carries it wrapped in the quaternion).
    """

    radius_m: float = 0.5
    period_s: float = 9.0

    def __post_init__(self) -> None:
        if not (self.radius_m > 0.0 and self.period_s > 0.0):
            raise ValueError("radius_m and period_s must be > 0")

    def pose_at(self, t_s: float) -> Pose2D:
        """The pose at time ``t_s``."""
        omega_radps = 2.0 * math.pi / self.period_s
        angle = omega_radps * t_s
        return Pose2D(
            self.radius_m * math.cos(angle), self.radius_m * math.sin(angle), 0.5 * math.pi + angle
        )


def sample_truth(truth: TruthSource, t_s: float) -> Pose2D:
    """The pose of any truth source at simulated time ``t_s``."""
    if isinstance(truth, DiffDrivePlant):
        return truth.state().pose
    if isinstance(truth, TimedTruth):
        return truth.pose_at(t_s)
    return truth()


def motive_pose(pose: Pose2D, height_m: float) -> tuple[Vec3, Quat]:
    """Ground pose to Motive's Y-up frame: X = x, Y = height, Z = -y, rotation psi about +Y."""
    half = 0.5 * pose.theta_rad
    return (pose.x_m, height_m, -pose.y_m), (0.0, math.sin(half), 0.0, math.cos(half))
