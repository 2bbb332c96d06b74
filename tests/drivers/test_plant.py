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


def test_omega_scale_turns_faster_and_tightens_circle() -> None:
    omega, v = 1.0, 0.2
    plant = DiffDrivePlant(PlantParams(omega_scale=1.25), pose=Pose2D(0.0, 0.0, 0.0))
    plant.command_body(v, omega)
    run(plant, 1.0)
    state = plant.state()
    assert state.pose.theta_rad == pytest.approx(1.25)  # the turn rate is 1.25x the command
    radius_m = v / (1.25 * omega)  # the forward speed is as commanded: a tighter circle
    assert state.pose.x_m == pytest.approx(radius_m * math.sin(1.25))
    assert state.pose.y_m == pytest.approx(radius_m * (1.0 - math.cos(1.25)))
    with pytest.raises(ValueError, match="omega_scale"):
        PlantParams(omega_scale=0.0)


def test_a_clocked_plant_names_its_clock_origin() -> None:
    now = [100.0]
    plant = DiffDrivePlant(clock=lambda: now[0])
    now[0] = 100.25
    assert plant.clock_origin_s + plant.state().time_s == pytest.approx(100.25)


def test_non_finite_command_stops() -> None:
    plant = DiffDrivePlant()
    plant.command_wheels(math.nan, 0.3)
    run(plant, 0.5)
    assert plant.state().pose == Pose2D(0.0, 0.0, 0.0)


def test_bad_params_rejected() -> None:
    with pytest.raises(ValueError, match="wheel_base_m"):
        PlantParams(wheel_base_m=0.0)


class ManualClock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_a_self_clocked_plant_goes_where_a_stepped_one_goes() -> None:
    """With a clock the plant advances itself on every command and read, exactly as if it
    had been stepped (the world simulator needs no thread stepping it)."""
    params = PlantParams(actuation_latency_s=0.05, start_delay_s=0.1)
    clock = ManualClock()
    timed = DiffDrivePlant(params, clock=clock)
    stepped = DiffDrivePlant(params)
    for plant_cmd in ((0.2, 0.5), (0.1, -0.3), (0.0, 0.0)):
        timed.command_body(*plant_cmd)
        stepped.command_body(*plant_cmd)
        for dt_s in (0.013, 0.2, 0.0004, 0.4):
            clock.now_s += dt_s
            stepped.step(dt_s)
            a, b = timed.state(), stepped.state()
            assert a.time_s == pytest.approx(b.time_s, abs=1e-12)
            assert a.pose.x_m == pytest.approx(b.pose.x_m, abs=1e-12)
            assert a.pose.y_m == pytest.approx(b.pose.y_m, abs=1e-12)
            assert a.pose.theta_rad == pytest.approx(b.pose.theta_rad, abs=1e-12)
    assert timed.state().pose.x_m != 0.0
    with pytest.raises(RuntimeError, match="steps itself"):
        timed.step(0.01)


def test_the_world_simulator_runs_no_plant_stepping_thread(tmp_path: object) -> None:
    """It used to step the plant from a thread waking 500 times a second; now only the
    firmware (50 Hz) and Motive (the mocap rate) wake, and the robot still moves."""
    import threading
    import time
    from pathlib import Path

    from drivers.sim.world import WorldParams, WorldSim

    assert isinstance(tmp_path, Path)
    before = set(threading.enumerate())
    world = WorldSim(WorldParams(link_path=str(tmp_path / "kobuki"), start_pose=Pose2D(0, 0, 0)))
    with world:
        started = {t.name for t in set(threading.enumerate()) - before}
        world.plant.command_body(0.2, 0.0)
        time.sleep(0.1)
        moved_m = world.truth().x_m
    assert started == {"kobuki-firmware", "motive-sim"}
    assert moved_m > 0.005  # 0.2 m/s for 0.1 s (at least a quarter of it on a busy machine)
