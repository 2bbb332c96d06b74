"""References: closed forms, flatness against finite differences, drivability errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gains import Circle, FigureEight, Line, TrajectoryError, WaypointCurve, load_waypoints
from gains.reference import Reference


def numeric_profile(ref: Reference, t: np.ndarray, h: float = 1e-5) -> tuple[np.ndarray, ...]:
    """Heading, speed and turn rate from finite differences of the position alone."""

    def pos(s: np.ndarray) -> np.ndarray:
        return ref.flat(np.asarray(s))[0]

    vel = (pos(t + h) - pos(t - h)) / (2 * h)
    acc = (pos(t + h) - 2 * pos(t) + pos(t - h)) / h**2
    speed = np.hypot(vel[:, 0], vel[:, 1])
    omega = (vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / speed**2
    return np.arctan2(vel[:, 1], vel[:, 0]), speed, omega


def test_circle_matches_thesis_equations() -> None:
    ref = Circle(0.5, 9.0)
    w = 2 * math.pi / 9.0
    t = np.linspace(0, 27, 101)
    p = ref.profile(t)
    np.testing.assert_allclose(p.x_m, 0.5 * np.cos(w * t), atol=1e-15)
    np.testing.assert_allclose(p.y_m, 0.5 * np.sin(w * t), atol=1e-15)
    np.testing.assert_allclose(p.theta_rad, math.pi / 2 + w * t)
    np.testing.assert_allclose(p.v_mps, 0.5 * w)
    np.testing.assert_allclose(p.omega_radps, w)
    state, u = ref.state_input(2.0)
    np.testing.assert_allclose(state, [0.5 * math.cos(2 * w), 0.5 * math.sin(2 * w), math.pi / 2 + 2 * w])
    np.testing.assert_allclose(u, [0.5 * w, w])


@pytest.mark.parametrize(
    "ref",
    [
        FigureEight(1.0, 30.0),
        Line(0.3, heading_rad=0.7, x0_m=1.0, y0_m=-2.0),
        WaypointCurve(np.array([0.0, 4.0, 8.0, 12.0]), np.array([0.0, 1.0, 1.5, 1.0]), np.array([0.0, 0.3, 1.0, 1.6])),
    ],
    ids=["figure8", "line", "waypoints"],
)
def test_flatness_matches_finite_differences(ref: Reference) -> None:
    t = np.linspace(0.5, 11.5, 57)
    heading, speed, omega = numeric_profile(ref, t)
    p = ref.profile(t)
    np.testing.assert_allclose(np.angle(np.exp(1j * (p.theta_rad - heading))), 0.0, atol=1e-7)
    np.testing.assert_allclose(p.v_mps, speed, rtol=1e-7)
    np.testing.assert_allclose(p.omega_radps, omega, atol=1e-4)


def test_figure_eight_heading_is_continuous_and_integrates_omega() -> None:
    ref = FigureEight(1.0, 20.0)
    t = np.linspace(0.0, 60.0, 60001)
    p = ref.profile(t)
    assert np.abs(np.diff(p.theta_rad)).max() < 0.01
    integral = p.theta_rad[0] + np.concatenate([[0.0], np.cumsum(0.5 * (p.omega_radps[1:] + p.omega_radps[:-1]) * np.diff(t))])
    np.testing.assert_allclose(p.theta_rad, integral, atol=1e-6)
    # scalar queries land on the same branch as the dense profile
    for ts in (13.37, 47.0, 59.99):
        assert ref.state_input(ts)[0][2] == pytest.approx(np.interp(ts, t, p.theta_rad), abs=1e-5)


def test_waypoints_pass_through_points(tmp_path: Path) -> None:
    path = tmp_path / "wp.csv"
    path.write_text("# a gentle curve\nt_s,x_m,y_m\n0,0,0\n5,1,0.2\n10,2,1\n15,2.5,2\n")
    ref = load_waypoints(path)
    np.testing.assert_allclose(ref.flat(np.array([0.0, 5.0, 10.0, 15.0]))[0], [[0.0, 0.0], [1.0, 0.2], [2.0, 1.0], [2.5, 2.0]], atol=1e-12)
    ref.check_drivable(15.0)
    with pytest.raises(TrajectoryError, match="past the last waypoint"):
        ref.check_drivable(16.0)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("0,0,0\n1,1\n2,2,2\n", "row 2 has 2 fields"),
        ("0,0,0\n1,x,1\n2,2,2\n", "row 2"),
        ("0,0,0\n2,1,1\n1,2,2\n", "times must increase"),
        ("1,0,0\n2,1,1\n3,2,2\n", "t = 0"),
        ("0,0,0\n1,1,1\n", "at least 3"),
        ("# nothing\n", "no waypoints"),
        ("0,0,0\n1,nan,1\n2,2,2\n", "finite"),
    ],
    ids=["short-row", "not-number", "decreasing", "late-start", "too-few", "empty", "nan"],
)
def test_bad_waypoint_files(tmp_path: Path, content: str, message: str) -> None:
    path = tmp_path / "wp.csv"
    path.write_text(content)
    with pytest.raises(TrajectoryError, match=message):
        load_waypoints(path)


def test_unreadable_waypoint_file(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryError, match="cannot read"):
        load_waypoints(tmp_path / "missing.csv")


def test_undrivable_references_name_time_and_value() -> None:
    with pytest.raises(TrajectoryError, match=r"v = -0.1 m/s at t = 0.000 s"):
        Line(-0.1).check_drivable(5.0)
    with pytest.raises(TrajectoryError, match=r"v = 0 m/s"):
        Line(0.0).check_drivable(5.0)
    with pytest.raises(TrajectoryError, match=r"outer wheel needs 3.8\d+ m/s at t = 0.000 s, above the 0.7"):
        Circle(0.5, 1.0).check_drivable(5.0)
    # a path that stops half way: speed crosses zero at t = 5
    stop = WaypointCurve(np.array([0.0, 5.0, 10.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 0.0]))
    with pytest.raises(TrajectoryError, match=r"forward speed must stay > 0.*t = 5.0"):
        stop.check_drivable(10.0)


@pytest.mark.parametrize(("radius", "period"), [(-0.5, 9.0), (0.5, 0.0), (math.nan, 9.0), (0.5, math.inf)])
def test_bad_circle_parameters(radius: float, period: float) -> None:
    with pytest.raises(TrajectoryError, match="must be a finite number > 0"):
        Circle(radius, period)


def test_thesis_cases_are_drivable() -> None:
    for radius, period in [(0.5, 9), (0.5, 18), (0.2, 3.6), (1.0, 18), (1.25, 22)]:
        Circle(radius, period).check_drivable(3 * period)
