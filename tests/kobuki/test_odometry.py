"""Odometry: 16-bit tick and timestamp wrap, gyro heading, the official bugs fixed."""

from __future__ import annotations

import math

import pytest

from drivers.hal import Pose2D
from drivers.kobuki.feedback import BasicSensors, Inertial
from drivers.kobuki.odometry import OdometryIntegrator
from drivers.kobuki.protocol import TICKS_PER_METRE


def basic(ts: int, left: int, right: int) -> BasicSensors:
    return BasicSensors(ts & 0xFFFF, 0, 0, 0, left & 0xFFFF, right & 0xFFFF, 0, 0, 0, 0, 160, 0)


def drive(odo: OdometryIntegrator, *, ts0: int, enc0: int, n: int, dl: float, dr: float,
          angle: list[int] | None = None) -> None:
    for k in range(n + 1):
        inertial = Inertial(angle[k], 0) if angle is not None else None
        odo.update(basic(ts0 + 20 * k, enc0 + round(k * dl), enc0 + round(k * dr)), inertial,
                   0.02 * k)


def test_first_packet_is_the_reference() -> None:
    odo = OdometryIntegrator()
    out = odo.update(basic(1234, 40000, 5), None, 1.0)
    assert (out.pose, out.v_mps, out.left_m) == (Pose2D(0, 0, 0), 0.0, 0.0)


def test_straight_across_tick_and_timestamp_wrap() -> None:
    odo = OdometryIntegrator(use_gyro_heading=False)
    per_packet = 0.2 * 0.02 * TICKS_PER_METRE  # 0.2 m/s
    drive(odo, ts0=65536 - 200, enc0=65536 - 300, n=100, dl=per_packet, dr=per_packet)
    out = odo.current()
    assert out.pose.x_m == pytest.approx(0.4, abs=1e-3)
    assert out.pose.y_m == pytest.approx(0.0, abs=1e-9)
    assert out.v_mps == pytest.approx(0.2, rel=0.02)
    assert out.left_m == pytest.approx(0.4, abs=1e-3)


def test_reverse_across_wrap() -> None:
    odo = OdometryIntegrator(use_gyro_heading=False)
    drive(odo, ts0=0, enc0=100, n=50, dl=-40.0, dr=-40.0)
    assert odo.current().pose.x_m == pytest.approx(-50 * 40 / TICKS_PER_METRE, abs=1e-4)


def test_encoder_spin_uses_the_wheel_base() -> None:
    odo = OdometryIntegrator(use_gyro_heading=False, wheel_base_m=0.230)
    per = 0.115 * 0.02 * TICKS_PER_METRE  # 1 rad/s with b = 0.230
    drive(odo, ts0=0, enc0=0, n=100, dl=-per, dr=per)
    out = odo.current()
    assert out.pose.theta_rad == pytest.approx(2.0, abs=5e-3)
    assert out.omega_radps == pytest.approx(1.0, rel=0.02)
    assert math.hypot(out.pose.x_m, out.pose.y_m) < 1e-6


def test_gyro_heading_is_continuous_across_the_180_wrap() -> None:
    odo = OdometryIntegrator(use_gyro_heading=True)
    angles = [((17000 + 100 * k + 18000) % 36000) - 18000 for k in range(41)]  # 170 -> 210 deg
    drive(odo, ts0=0, enc0=0, n=40, dl=0.0, dr=0.0, angle=angles)
    assert odo.current().pose.theta_rad == pytest.approx(math.radians(40.0), abs=1e-6)


def test_reset_resets_the_heading_too() -> None:
    odo = OdometryIntegrator(use_gyro_heading=True)
    drive(odo, ts0=0, enc0=0, n=10, dl=10, dr=10, angle=[100 * k for k in range(11)])
    odo.reset(Pose2D(1.0, 2.0, 0.5))
    odo.update(basic(220, 120, 120), Inertial(1100, 0), 0.3)
    out = odo.current()
    assert out.pose.theta_rad == pytest.approx(0.5 + math.radians(1.0))
    step_m, mid = 20 / TICKS_PER_METRE, 0.5 + math.radians(0.5)
    assert out.pose.x_m == pytest.approx(1.0 + step_m * math.cos(mid))
    assert out.pose.y_m == pytest.approx(2.0 + step_m * math.sin(mid))


def test_repeated_timestamp_keeps_rates_and_a_long_gap_rereferences() -> None:
    odo = OdometryIntegrator(use_gyro_heading=False)
    odo.update(basic(0, 0, 0), None, 0.0)
    odo.update(basic(20, 50, 50), None, 0.02)
    v = odo.current().v_mps
    odo.update(basic(20, 50, 50), None, 0.03)
    assert odo.current().v_mps == v
    odo.update(basic(20 + 10_000, 9000, 9000), None, 10.0)  # 10 s later: not integrated
    assert odo.current().left_m == pytest.approx(50 / TICKS_PER_METRE)
    assert odo.current().v_mps == 0.0
