"""OdometryPoseSource: a base's wheel odometry as the pose (the ``odometry:`` driver),
anchored at a known start pose (``odometry:?start=x,y,theta``)."""

from __future__ import annotations

import math

from drivers.driver_url import DriverUrl
from drivers.hal import Base, Pose2D, PoseSample, PoseSourceBase, nearest_branch_offset_rad

__all__ = ["DEFAULT_START", "OdometryPoseSource", "start_from_url"]

DEFAULT_START = Pose2D(0.4, 0.0, math.pi / 2)  # the thesis's start on the 0.5 m circle


def start_from_url(url: DriverUrl) -> Pose2D:
    """The URL's ``start=x,y,theta`` (metres, radians), else DEFAULT_START."""
    url.only(query=("start",))
    text = url.query.get("start")
    if text is None:
        return DEFAULT_START
    try:
        x, y, theta = (float(v) for v in text.split(","))
    except ValueError:
        raise url.error("start must be x,y,theta (m, m, rad)") from None
    if not all(math.isfinite(v) for v in (x, y, theta)):
        raise url.error("start must be finite")
    return Pose2D(x, y, theta)


class OdometryPoseSource(PoseSourceBase):
    """The base's odometry composed onto ``start`` (loop thread only)."""

    def __init__(self, base: Base, start: Pose2D) -> None:
        self._base = base
        self._start = start
        self._origin = base.odometry().pose
        self._offset_rad = 0.0

    def set_reference_angle(self, theta_rad: float) -> None:
        """Re-anchor at the start pose, heading on the branch nearest ``theta_rad``."""
        self._origin = self._base.odometry().pose
        self._offset_rad = nearest_branch_offset_rad(theta_rad, self._start.theta_rad)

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

    def untracked_reason(self) -> str:
        """Odometry always has a pose."""
        return "odometry has a pose"
