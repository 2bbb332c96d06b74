"""From a Motive rigid body (position, quaternion) to a ground pose (x, y, psi) in the world."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from drivers.hal import Pose2D

__all__ = ["GroundProjection", "UpAxis", "wrap_angle"]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def wrap_angle(angle_rad: float) -> float:
    """The angle in (-pi, pi]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


class UpAxis(Enum):
    """Which Motive axis points up (Motive's "Up Axis" streaming setting)."""

    Y = "y"
    Z = "z"


@dataclass(frozen=True, slots=True)
class GroundProjection:
    """Projects a rigid body onto the ground plane of the world (REP-103: x, y, z up).

    Y-up (Motive's default): (x, y) = (X, -Z), psi = atan2(2(qw qy - qx qz), 1 - 2(qy^2 + qz^2)),
    the heading of the body's +X axis, counter-clockwise seen from above.
    Z-up: (x, y) = (X, Y), psi = atan2(2(qw qz + qx qy), 1 - 2(qy^2 + qz^2)).
    yaw_offset_rad is added to psi (a body not created facing +x); the result is wrapped.
    frame_rotation_rad then turns the whole ground frame about its origin: the pose (x, y,
    psi) becomes (R(a) (x, y), psi + a). A fleet on one path uses it (each robot's daemon
    sees the shared circle turned back by its own phase, so it tracks the table as shipped;
    the unicycle's kinematics and the law are the same in every rotated frame).
    """

    up_axis: UpAxis = UpAxis.Y
    yaw_offset_rad: float = 0.0
    frame_rotation_rad: float = 0.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.yaw_offset_rad):
            raise ValueError("yaw_offset_rad must be finite")
        if not math.isfinite(self.frame_rotation_rad):
            raise ValueError("frame_rotation_rad must be finite")

    def project(self, position: Vec3, orientation: Quat) -> Pose2D | None:
        """The ground pose, or None for a non-finite position or a degenerate quaternion."""
        x, y, z = position
        qx, qy, qz, qw = orientation
        norm2 = qx * qx + qy * qy + qz * qz + qw * qw
        values = (x, y, z, norm2)
        if not all(math.isfinite(v) for v in values) or not 0.5 < norm2 < 1.5:
            return None
        if self.up_axis is UpAxis.Y:
            ground_x, ground_y = x, -z
            psi = math.atan2(2.0 * (qw * qy - qx * qz), norm2 - 2.0 * (qy * qy + qz * qz))
        else:
            ground_x, ground_y = x, y
            psi = math.atan2(2.0 * (qw * qz + qx * qy), norm2 - 2.0 * (qy * qy + qz * qz))
        turn = self.frame_rotation_rad
        if turn != 0.0:
            c, s = math.cos(turn), math.sin(turn)
            ground_x, ground_y = c * ground_x - s * ground_y, s * ground_x + c * ground_y
        return Pose2D(ground_x, ground_y, wrap_angle(psi + self.yaw_offset_rad + turn))
