"""Wheel odometry from Kobuki encoders, with 16-bit tick and timestamp wrap and gyro heading.

Fixes over the official stack: the first packet sets the reference for ticks, timestamp
and heading (no garbage first velocity); timestamp gaps are read modulo 2^16 and a gap
too long to trust (or a device restart) re-references instead of integrating; the pose
is integrated along the arc's mid-heading rather than the previous heading; resetting
the odometry resets the heading too. The heading is continuous (not wrapped).
"""

from __future__ import annotations

import math
from typing import Final

from drivers.hal import Odometry, Pose2D
from drivers.kobuki.feedback import BasicSensors, Inertial
from drivers.kobuki.protocol import CDEG_TO_RAD, FIRMWARE_WHEEL_BASE_M, METRES_PER_TICK

__all__ = ["Odometry", "OdometryIntegrator"]

# Beyond this gap between packets the tick deltas may have wrapped more than once.
_MAX_GAP_S: Final = 5.0


def _signed16(delta: int) -> int:
    delta &= 0xFFFF
    return delta - 0x10000 if delta >= 0x8000 else delta


def _wrap_pi(angle_rad: float) -> float:
    return math.remainder(angle_rad, 2.0 * math.pi)


class OdometryIntegrator:
    """Integrates basic-sensor (and inertial) sub-payloads into an Odometry.

    wheel_base_m: used for the encoder heading (0.230 is the Kobuki; Quanser quotes 0.235).
    use_gyro_heading: take heading and turn rate from the factory-calibrated gyro heading.
    """

    def __init__(
        self,
        *,
        wheel_base_m: float = FIRMWARE_WHEEL_BASE_M,
        use_gyro_heading: bool = True,
        metres_per_tick: float = METRES_PER_TICK,
    ) -> None:
        if not wheel_base_m > 0.0 or not metres_per_tick > 0.0:
            raise ValueError("wheel_base_m and metres_per_tick must be > 0")
        self._wheel_base_m = wheel_base_m
        self._use_gyro = use_gyro_heading
        self._m_per_tick = metres_per_tick
        self._prev: tuple[int, int, int, int | None] | None = None
        self._x_m = self._y_m = self._theta_rad = 0.0
        self._v_mps = self._omega_radps = 0.0
        self._left_m = self._right_m = 0.0
        self._stamp_s = 0.0
        # The Odometry value of the state above, built on first ask after each change (the
        # loop asks twice as often as packets arrive); None when stale.
        self._current: Odometry | None = None

    def current(self) -> Odometry:
        current = self._current
        if current is None:
            current = self._current = self._build()
        return current

    def _build(self) -> Odometry:
        return Odometry(
            Pose2D(self._x_m, self._y_m, self._theta_rad),
            self._v_mps,
            self._omega_radps,
            self._left_m,
            self._right_m,
            self._stamp_s,
        )

    def reset(self, pose: Pose2D) -> None:
        """Put the odometry frame's robot at ``pose`` (heading included) and zero the rates."""
        self._x_m, self._y_m, self._theta_rad = pose.x_m, pose.y_m, pose.theta_rad
        self._v_mps = self._omega_radps = 0.0
        self._current = None

    def rereference(self) -> None:
        """Take the next packet as a new reference (after a reconnect to a possibly new device)."""
        self._prev = None

    def update(self, basic: BasicSensors, inertial: Inertial | None, stamp_s: float) -> Odometry:
        if inertial is None:
            self.advance(basic.timestamp_ms, basic.left_encoder, basic.right_encoder, None, 0,
                         stamp_s=stamp_s)
        else:
            self.advance(basic.timestamp_ms, basic.left_encoder, basic.right_encoder,
                         inertial.angle_cdeg, inertial.angle_rate_cdeg_s, stamp_s=stamp_s)
        return self.current()

    def advance(self, timestamp_ms: int, left_encoder: int, right_encoder: int,
                angle_cdeg: int | None, angle_rate_cdeg_s: int, *, stamp_s: float) -> None:
        """As update(), from the raw values (angle None: the packet had no inertial block)."""
        now = (timestamp_ms, left_encoder, right_encoder, angle_cdeg)
        prev, self._prev = self._prev, now
        self._stamp_s = stamp_s
        self._current = None
        if prev is None:
            return
        dt_s = _signed16(timestamp_ms - prev[0]) / 1000.0
        if dt_s < 0.0 or dt_s > _MAX_GAP_S:
            self._v_mps = self._omega_radps = 0.0
            return
        left_m = _signed16(left_encoder - prev[1]) * self._m_per_tick
        right_m = _signed16(right_encoder - prev[2]) * self._m_per_tick
        ds_m = 0.5 * (left_m + right_m)
        prev_angle = prev[3]
        if self._use_gyro and angle_cdeg is not None and prev_angle is not None:
            dtheta = _wrap_pi((angle_cdeg - prev_angle) * CDEG_TO_RAD)
            omega = angle_rate_cdeg_s * CDEG_TO_RAD
        else:
            dtheta = (right_m - left_m) / self._wheel_base_m
            omega = dtheta / dt_s if dt_s > 0.0 else self._omega_radps
        mid = self._theta_rad + 0.5 * dtheta
        self._x_m += ds_m * math.cos(mid)
        self._y_m += ds_m * math.sin(mid)
        self._theta_rad += dtheta
        self._left_m += left_m
        self._right_m += right_m
        # A repeated timestamp keeps the previous rates, as the official driver does.
        if dt_s > 0.0:
            self._v_mps = ds_m / dt_s
            self._omega_radps = omega
