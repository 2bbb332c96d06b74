"""Helpers of the pose-pipeline tests: observations built from ground truth."""

from __future__ import annotations

import math

from drivers.natnet.protocol import NatNetVersion
from drivers.natnet.samples import LatencySource, RigidBodySample


def observation(
    x_m: float, y_m: float, psi_rad: float, *, t_s: float = 0.0, frame: int = 0, valid: bool = True
) -> RigidBodySample:
    """A Y-up rigid-body sample of a robot at ground pose (x, y, psi), taken at t_s."""
    half = 0.5 * psi_rad
    return RigidBodySample(
        1,
        frame,
        t_s,
        (x_m, 0.1, -y_m),
        (0.0, math.sin(half), 0.0, math.cos(half)),
        valid,
        0.0,
        0.0,
        LatencySource.FIXED,
        t_s,
        NatNetVersion(4, 1),
    )
