"""(v, omega) <-> (speed, radius): the official conversion and the firmware's inverse."""

from __future__ import annotations

import math
import random

import pytest

from drivers.kobuki.convert import (
    body_velocity_from_speed_radius,
    speed_radius_from_velocity,
    wheel_speeds_from_speed_radius,
)

OFFICIAL = [
    ((0.0, 0.0), (0, 0)),
    ((0.1, 0.0), (100, 0)),
    ((-0.2, 0.0), (-200, 0)),
    ((0.0, 1.0), (115, 1)),
    ((0.0, -0.5), (-57, 1)),  # -57.5 truncated toward zero, not rounded
    ((0.2, 0.5), (257, 400)),
    ((0.2, -0.5), (257, -400)),
    ((-0.2, 0.5), (-257, -400)),
    ((0.5, 0.00015), (500, 32767)),  # radius clamped, speed from the unclamped radius
    ((0.0005, 1.0), (115, 1)),  # |R| <= 1 mm: spin
    ((0.5, 0.00009), (500, 0)),  # |omega| < 1e-4: straight
    ((40.0, 0.0), (32767, 0)),  # speed clamped to int16
    ((-40.0, 0.0), (-32768, 0)),
    ((math.nan, 0.3), (0, 0)),  # non-finite input stops
    ((0.1, math.inf), (0, 0)),
]


@pytest.mark.parametrize(("velocity", "expected"), OFFICIAL, ids=[str(c[0]) for c in OFFICIAL])
def test_official_conversion(velocity: tuple[float, float], expected: tuple[int, int]) -> None:
    assert speed_radius_from_velocity(*velocity) == expected


def test_slow_reverse_turn_keeps_its_sign() -> None:
    """RVD #571: slow reverse with a turn must not invert the turn."""
    speed, radius = speed_radius_from_velocity(-0.05, 0.3)
    v, omega = body_velocity_from_speed_radius(speed, radius)
    assert v < 0 and omega > 0


def test_firmware_inverse_matches_the_spec_table() -> None:
    assert wheel_speeds_from_speed_radius(100, 0) == (0.1, 0.1)
    assert wheel_speeds_from_speed_radius(115, 1) == (-0.115, 0.115)
    left, right = wheel_speeds_from_speed_radius(257, 400)
    assert right == pytest.approx(0.257) and left == pytest.approx(0.257 * 285 / 515)
    left, right = wheel_speeds_from_speed_radius(257, -400)
    assert left == pytest.approx(0.257) and right == pytest.approx(0.257 * 285 / 515)


def test_round_trip_is_close_to_the_request() -> None:
    rng = random.Random(4)
    for _ in range(5000):
        v, omega = rng.uniform(-0.5, 0.5), rng.uniform(-3.0, 3.0)
        v2, omega2 = body_velocity_from_speed_radius(*speed_radius_from_velocity(v, omega))
        if abs(omega) < 1e-4 or abs(1000 * v / omega) < 100:
            continue  # spins and tight turns, where 1 mm of radius truncation matters
        # int16 truncation of speed (< 1 mm/s) and radius (< 1 mm) bounds the error.
        assert v2 == pytest.approx(v, abs=3e-3)
        assert omega2 == pytest.approx(omega, abs=2e-2)


def test_outer_wheel_saturates_and_the_radius_is_kept() -> None:
    left, right = wheel_speeds_from_speed_radius(1000, 500)
    assert right == pytest.approx(0.7)
    assert left / right == pytest.approx((500 - 115) / (500 + 115))
    assert wheel_speeds_from_speed_radius(-900, 0) == (-0.7, -0.7)
