"""Body velocity <-> Kobuki (speed, radius), as the official driver and the firmware do it.

``speed_radius_from_velocity`` reproduces the official driver (kobuki_core
``DiffDrive::velocityCommands``) bit for bit, clamping and truncation toward zero
included, so the robot gets exactly the bytes it would get from the official stack.
``wheel_speeds_from_speed_radius`` is the inverse the firmware executes.
"""

from __future__ import annotations

import math
from typing import Final

from drivers.kobuki.protocol import FIRMWARE_WHEEL_BASE_M, MAX_WHEEL_SPEED_MPS

__all__ = [
    "body_velocity_from_speed_radius",
    "speed_radius_from_velocity",
    "wheel_speeds_from_speed_radius",
]

_EPSILON: Final = 1e-4
_I16_MIN: Final = -32768
_I16_MAX: Final = 32767
# Radius values with a special meaning rather than a turn radius.
RADIUS_STRAIGHT: Final = 0
RADIUS_SPIN: Final = 1


def _to_i16(value: float) -> int:
    """Clamp to int16 and truncate toward zero, as the C++ cast to short after clamping."""
    return int(max(float(_I16_MIN), min(float(_I16_MAX), value)))


def speed_radius_from_velocity(
    v_mps: float, omega_radps: float, *, wheel_base_m: float = FIRMWARE_WHEEL_BASE_M
) -> tuple[int, int]:
    """(speed mm/s of the outer wheel, radius mm) for a body velocity; non-finite input stops."""
    if not (math.isfinite(v_mps) and math.isfinite(omega_radps)):
        return 0, 0
    if abs(omega_radps) < _EPSILON:
        return _to_i16(1000.0 * v_mps), RADIUS_STRAIGHT
    radius_mm = 1000.0 * v_mps / omega_radps
    if abs(v_mps) < _EPSILON or abs(radius_mm) <= 1.0:
        return _to_i16(1000.0 * wheel_base_m * omega_radps / 2.0), RADIUS_SPIN
    if radius_mm > 0.0:
        speed = (radius_mm + 1000.0 * wheel_base_m / 2.0) * omega_radps
    else:
        speed = (radius_mm - 1000.0 * wheel_base_m / 2.0) * omega_radps
    return _to_i16(speed), _to_i16(radius_mm)


def wheel_speeds_from_speed_radius(
    speed_mmps: int,
    radius_mm: int,
    *,
    wheel_base_m: float = FIRMWARE_WHEEL_BASE_M,
    max_wheel_speed_mps: float = MAX_WHEEL_SPEED_MPS,
) -> tuple[float, float]:
    """(left, right) wheel speeds in m/s the firmware runs for a base-control command.

    Radius 0 drives straight, +1 spins counter-clockwise at ``speed`` per wheel, -1 (never
    sent by the driver, undocumented) is taken as the mirror image. Otherwise ``speed`` is
    the outer wheel's. If the outer wheel exceeds the limit it is thresholded and the inner
    wheel scaled with it, so the turn radius is kept.
    """
    speed_mps = speed_mmps / 1000.0
    half_base_mm = 500.0 * wheel_base_m
    if radius_mm == RADIUS_STRAIGHT:
        left, right = speed_mps, speed_mps
    elif radius_mm == RADIUS_SPIN:
        left, right = -speed_mps, speed_mps
    elif radius_mm == -RADIUS_SPIN:
        left, right = speed_mps, -speed_mps
    elif radius_mm > 0:
        right = speed_mps
        left = speed_mps * (radius_mm - half_base_mm) / (radius_mm + half_base_mm)
    else:
        left = speed_mps
        right = speed_mps * (radius_mm + half_base_mm) / (radius_mm - half_base_mm)
    outer = max(abs(left), abs(right))
    if outer > max_wheel_speed_mps:
        scale = max_wheel_speed_mps / outer
        left, right = left * scale, right * scale
    return left, right


def body_velocity_from_speed_radius(
    speed_mmps: int, radius_mm: int, *, wheel_base_m: float = FIRMWARE_WHEEL_BASE_M
) -> tuple[float, float]:
    """(v m/s, omega rad/s) the firmware executes for a command, before wheel saturation."""
    left, right = wheel_speeds_from_speed_radius(
        speed_mmps, radius_mm, wheel_base_m=wheel_base_m, max_wheel_speed_mps=math.inf
    )
    return 0.5 * (left + right), (right - left) / wheel_base_m
