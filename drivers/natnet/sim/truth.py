"""Where the simulated Motive server gets the true pose, and how it becomes Motive's Y-up pose."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from drivers.hal import Pose2D
from drivers.natnet.wire import Quat, Vec3
from drivers.plant import DiffDrivePlant

__all__ = [
    "CircleTruth",
    "TimedTruth",
    "TruthReader",
    "TruthSource",
    "motive_pose",
    "sample_truth",
]


@runtime_checkable
class TimedTruth(Protocol):
    """A truth that knows the pose at any simulated time (seconds since the server started)."""

    def pose_at(self, t_s: float) -> Pose2D: ...


TruthSource = Callable[[], Pose2D] | DiffDrivePlant | TimedTruth


@dataclass(frozen=True, slots=True)
class CircleTruth:
    """The thesis's nominal circle (gains/README.md, References): counter-clockwise, from
    (r, 0) at t = 0.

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


class TruthReader:
    """A truth source read once per frame at the frame's send time, ``latency_s`` after its
    exposure time ``t_s`` (the server wakes once per frame, to send it).

    A TimedTruth is asked for ``t_s`` itself. A live truth (a plant, a callable) only knows
    the pose now, so the pose at ``t_s`` is interpolated between the two newest reads (one
    frame period apart, the heading by its short way round): the streamed pose stays
    ``latency_s`` old, as Motive's. The kind of source is settled once, here, not per frame.
    Owned by the server's thread.
    """

    def __init__(self, truth: TruthSource) -> None:
        self._timed: Callable[[float], Pose2D] | None = None
        self._live: Callable[[], Pose2D] | None = None
        if isinstance(truth, DiffDrivePlant):
            plant = truth
            self._live = lambda: plant.state().pose
        elif isinstance(truth, TimedTruth):
            self._timed = truth.pose_at
        else:
            self._live = truth
        self._before: tuple[float, Pose2D] | None = None
        self._after: tuple[float, Pose2D] | None = None

    def read(self, now_s: float) -> None:
        """Read a live truth at simulated time ``now_s`` (once per wake, before ``at``)."""
        if self._live is not None:
            self._before, self._after = self._after, (now_s, self._live())

    def at(self, t_s: float) -> Pose2D:
        """The pose at exposure time ``t_s`` (no later than the newest read)."""
        if self._timed is not None:
            return self._timed(t_s)
        after, before = self._after, self._before
        if after is None:
            raise RuntimeError("read() the live truth first")
        if before is None or t_s >= after[0] or after[0] <= before[0]:
            return after[1]
        (s0, p0), (s1, p1) = before, after
        if t_s <= s0:
            return p0
        k = (t_s - s0) / (s1 - s0)
        turn = math.remainder(p1.theta_rad - p0.theta_rad, 2.0 * math.pi)
        return Pose2D(p0.x_m + k * (p1.x_m - p0.x_m), p0.y_m + k * (p1.y_m - p0.y_m),
                      p0.theta_rad + k * turn)  # fmt: skip


def motive_pose(pose: Pose2D, height_m: float) -> tuple[Vec3, Quat]:
    """Ground pose to Motive's Y-up frame: X = x, Y = height, Z = -y, rotation psi about +Y."""
    half = 0.5 * pose.theta_rad
    return (pose.x_m, height_m, -pose.y_m), (0.0, math.sin(half), 0.0, math.cos(half))
