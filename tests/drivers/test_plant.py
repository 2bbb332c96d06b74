"""The differential-drive plant: straight lines, spins, latency, saturation, scale error."""

from __future__ import annotations

import math

import pytest

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams


def run(plant: DiffDrivePlant, seconds: float, dt_s: float = 0.01) -> None:
    for _ in range(round(seconds / dt_s)):
        plant.step(dt_s)


def test_straight_line_and_encoders() -> None:
    plant = DiffDrivePlant()
    plant.command_body(0.2, 0.0)
    run(plant, 2.0)
    state = plant.state()
    assert state.pose.x_m == pytest.approx(0.4, abs=1e-9)
    assert state.pose.y_m == pytest.approx(0.0, abs=1e-12)
    assert state.left_m == pytest.approx(0.4) and state.right_m == pytest.approx(0.4)


def test_circle_closes_exactly() -> None:
    radius_m, period_s = 0.5, 9.0
    omega = 2 * math.pi / period_s
    plant = DiffDrivePlant(pose=Pose2D(radius_m, 0.0, math.pi / 2))
    plant.command_body(radius_m * omega, omega)
    run(plant, period_s, dt_s=0.1)
    pose = plant.state().pose
    assert pose.x_m == pytest.approx(radius_m, abs=1e-9)
    assert pose.y_m == pytest.approx(0.0, abs=1e-9)
    assert pose.theta_rad == pytest.approx(math.pi / 2 + 2 * math.pi, abs=1e-9)


def test_latency_start_delay_and_saturation() -> None:
    plant = DiffDrivePlant(PlantParams(actuation_latency_s=0.2, start_delay_s=0.3))
    plant.command_wheels(5.0, -5.0)  # saturates at 0.7 m/s each way
    plant.step(0.25)
    assert plant.state().pose.theta_rad == 0.0  # still inside the start delay
    plant.step(0.05)  # t = 0.30
    plant.step(0.1)
    assert plant.state().right_mps == pytest.approx(-0.7)
    assert plant.state().pose.theta_rad == pytest.approx(-1.4 / 0.235 * 0.1)


def test_forward_speed_scale_widens_circle() -> None:
    plant = DiffDrivePlant(PlantParams(forward_speed_scale=1.2))
    plant.command_body(0.2, 0.0)
    run(plant, 1.0)
    assert plant.state().pose.x_m == pytest.approx(0.24)


def test_non_finite_command_stops() -> None:
    plant = DiffDrivePlant()
    plant.command_wheels(math.nan, 0.3)
    run(plant, 0.5)
    assert plant.state().pose == Pose2D(0.0, 0.0, 0.0)


def test_bad_params_rejected() -> None:
    with pytest.raises(ValueError, match="wheel_base_m"):
        PlantParams(wheel_base_m=0.0)
