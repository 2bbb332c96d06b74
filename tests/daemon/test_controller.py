"""The control law: nominal tracking, the gain's sign, corrections, and wheel saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gains import GainTable
from qbotd.control.controller import ControlParams, control, limit_wheels


def test_on_the_reference_the_command_is_the_nominal_input(table: GainTable) -> None:
    for t in (0.0, 3.3, 26.9):
        x_nom, u_nom = table.nominal_at(t)
        out = control(tuple(x_nom), t, table, ControlParams())
        assert (out.v_mps, out.omega_radps) == pytest.approx(tuple(u_nom), abs=1e-12)
        assert out.error == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_law_is_u_star_minus_k_error(table: GainTable) -> None:
    t = 4.2
    x_nom, u_nom = table.nominal_at(t)
    pose = (x_nom[0] + 0.01, x_nom[1] - 0.02, x_nom[2] + 0.03)
    out = control(pose, t, table, ControlParams())
    expected = u_nom - table.gain_at(t) @ (np.array(pose) - x_nom)
    assert (out.v_mps, out.omega_radps) == pytest.approx(tuple(expected), abs=1e-12)


def test_input_correction_scales_the_nominal_only(table: GainTable) -> None:
    x_nom, u_nom = table.nominal_at(1.0)
    out = control(tuple(x_nom), 1.0, table, ControlParams(v_correction=0.83))
    assert out.v_mps == pytest.approx(0.83 * u_nom[0]) and out.omega_radps == pytest.approx(u_nom[1])


def test_saturation_keeps_curvature() -> None:
    v, w, sat = limit_wheels(1.0, 2.0, 0.7, 0.235)
    assert sat and abs(v) + 0.5 * 0.235 * abs(w) == pytest.approx(0.7)
    assert w / v == pytest.approx(2.0)
    assert limit_wheels(0.1, 0.2, 0.7, 0.235) == (0.1, 0.2, False)


def test_far_off_poses_stay_within_the_wheel_limit(table: GainTable) -> None:
    rng = np.random.default_rng(2)
    for _ in range(500):
        pose = tuple(rng.uniform(-5, 5, 3))
        out = control(pose, float(rng.uniform(0, 27)), table, ControlParams())
        assert abs(out.v_mps) + 0.5 * 0.235 * abs(out.omega_radps) <= 0.7 + 1e-12


def test_non_finite_pose_gives_a_stop(table: GainTable) -> None:
    out = control((math.nan, 0.0, 0.0), 1.0, table, ControlParams())
    assert (out.v_mps, out.omega_radps) == (0.0, 0.0)
