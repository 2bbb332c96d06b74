"""Pose for the controller: mocap when fresh, else the last mocap pose moved by odometry.

When tracking is lost for a moment (sunlight, occlusion), the robot coasts on its
encoders from the last good mocap pose instead of jerking; how long it may coast is the
safety layer's decision (``coasting_s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.hal import Odometry, Pose2D, PoseSample

__all__ = ["CoastingEstimator", "FusedPose"]


@dataclass(frozen=True, slots=True)
class FusedPose:
    """The pose to control on. source: "mocap", "odometry" (coasting) or "none"."""

    pose: Pose2D | None
    age_s: float
    source: str
    coasting_s: float


_NONE = FusedPose(None, math.nan, "none", math.inf)


class CoastingEstimator:
    """Keeps the last fresh mocap pose and the odometry at that moment.

    fresh_s: a mocap pose older than this is stale and the estimate coasts.
    """

    def __init__(self, fresh_s: float) -> None:
        self._fresh_s = fresh_s
        self._anchor: Pose2D | None = None
        self._anchor_odo: Pose2D | None = None
        self._anchor_s = -math.inf

    def reset(self) -> None:
        """Forget the anchor (a new run, a new branch for the heading)."""
        self._anchor = None
        self._anchor_odo = None
        self._anchor_s = -math.inf

    def update(
        self, sample: PoseSample | None, odometry: Odometry | None, now_s: float
    ) -> FusedPose:
        """The pose now, from a fresh mocap sample or by coasting on ``odometry``."""
        if sample is not None and now_s - sample.stamp_s <= self._fresh_s:
            self._anchor = sample.pose_in_world
            self._anchor_odo = None if odometry is None else odometry.pose
            self._anchor_s = sample.stamp_s
            # a sample stamped a hair after the loop's wake-up is fresh, not from the future
            age_s = max(0.0, now_s - sample.stamp_s)
            return FusedPose(sample.pose_in_world, age_s, "mocap", 0.0)
        if self._anchor is None:
            return _NONE
        coasting_s = now_s - self._anchor_s
        if odometry is None or self._anchor_odo is None:
            return FusedPose(self._anchor, coasting_s, "held", coasting_s)
        a, o0, o1 = self._anchor, self._anchor_odo, odometry.pose
        # odometry displacement since the anchor, in the odometry frame's body axes at the anchor
        c0, s0 = math.cos(o0.theta_rad), math.sin(o0.theta_rad)
        dx, dy = o1.x_m - o0.x_m, o1.y_m - o0.y_m
        fwd, left = c0 * dx + s0 * dy, -s0 * dx + c0 * dy
        ca, sa = math.cos(a.theta_rad), math.sin(a.theta_rad)
        pose = Pose2D(
            a.x_m + ca * fwd - sa * left,
            a.y_m + sa * fwd + ca * left,
            a.theta_rad + (o1.theta_rad - o0.theta_rad),
        )
        return FusedPose(pose, coasting_s, "odometry", coasting_s)
