"""The run's frame and the world's: a pose source may turn the ground frame (a robot of a
fleet following the others on one circle sees the world turned back by its phase, so it
keeps the shipped table). The law works in the turned frame; what leaves the daemon
(telemetry, recordings, the other robots' separation) is in the world frame.

``turn_rad`` is the source's ``frame_rotation_rad``: pose_in_run = R(turn) pose_in_world.
"""

from __future__ import annotations

import math

__all__ = ["Vec3", "to_world", "xy_to_world"]

Vec3 = tuple[float, float, float]


def xy_to_world(x_m: float, y_m: float, turn_rad: float) -> tuple[float, float]:
    """A point of the run's frame in the world frame."""
    c, s = math.cos(turn_rad), math.sin(turn_rad)
    return c * x_m + s * y_m, -s * x_m + c * y_m


def to_world(turn_rad: float, pose: Vec3, nominal: Vec3, error: Vec3,
             measured: Vec3) -> tuple[Vec3, Vec3, Vec3, Vec3]:  # fmt: skip
    """A tick's pose, nominal, error (a difference: turned, not moved) and measured pose in
    the world frame; headings turned back by ``turn_rad`` (unwrapped, not wrapped)."""
    c, s = math.cos(turn_rad), math.sin(turn_rad)

    def point(v: Vec3) -> Vec3:
        return (c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2] - turn_rad)

    ex, ey = c * error[0] + s * error[1], -s * error[0] + c * error[1]
    return point(pose), point(nominal), (ex, ey, error[2]), point(measured)
