"""The Riccati solution: time order, independent tighter solve, and the CARE cross-check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from gains import Circle, FigureEight, Weights, build_table
from gains.riccati import RiccatiSolution, dense_gain, solve_riccati


@pytest.fixture(scope="module")
def default_solution() -> RiccatiSolution:
    return solve_riccati(Circle(0.5, 9.0), Weights(), duration_s=27.0, dt_s=0.01)


def test_terminal_condition_is_at_the_end_not_the_start(default_solution: RiccatiSolution) -> None:
    # Errata 1 and 3: P(Tf) = F sits at the last index, and K(Tf) = R^-1 B(Tf)' F.
    sol = default_solution
    np.testing.assert_allclose(sol.p[-1], np.eye(3), atol=1e-14)
    theta_end = math.pi / 2 + 2 * math.pi / 9.0 * 27.0
    b_end = np.array([[math.cos(theta_end), 0.0], [math.sin(theta_end), 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(sol.gains[-1], b_end.T, atol=1e-12)
    assert not np.allclose(sol.gains[0], sol.gains[-1], atol=1e-2)
    np.testing.assert_allclose(sol.times_s, np.arange(2701) * 0.01)


def test_solution_is_symmetric_positive_definite(default_solution: RiccatiSolution) -> None:
    p = default_solution.p
    np.testing.assert_array_equal(p, np.transpose(p, (0, 2, 1)))
    assert np.linalg.eigvalsh(p).min() > 0


@pytest.mark.parametrize("method", ["DOP853", "Radau"])
def test_grid_agrees_with_an_independent_tighter_solve(default_solution: RiccatiSolution, method: str) -> None:
    truth = dense_gain(Circle(0.5, 9.0), Weights(), duration_s=27.0, method=method, rtol=1e-12, atol=1e-14)
    err = np.abs(truth(default_solution.times_s) - default_solution.gains).max()
    assert err < 1e-8


def test_gains_far_from_the_end_equal_the_rotated_care_gain(default_solution: RiccatiSolution) -> None:
    # In the frame rotated by theta*, the circle's error dynamics are time-invariant:
    # A_b = [[0, w, 0], [-w, 0, v], [0, 0, 0]], B_b = [[1, 0], [0, 0], [0, 1]], and with
    # Q = diag(q, q, q3) the world gain is K(t) = K_b T(theta*(t)).
    w = 2 * math.pi / 9.0
    v = 0.5 * w
    a_b = np.array([[0.0, w, 0.0], [-w, 0.0, v], [0.0, 0.0, 0.0]])
    b_b = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    p_b = solve_continuous_are(a_b, b_b, np.eye(3), np.eye(2))
    k_b = b_b.T @ p_b
    sol = default_solution
    for k in range(0, 1500, 37):  # t in [0, 15) s, 12 s or more before the end
        theta = math.pi / 2 + w * sol.times_s[k]
        c, s = math.cos(theta), math.sin(theta)
        rotation = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        np.testing.assert_allclose(sol.gains[k], k_b @ rotation, atol=1e-6)


def test_other_paths_solve_too() -> None:
    table = build_table(FigureEight(1.0, 30.0), duration_s=30.0, dt_s=0.02)
    truth = dense_gain(table.reference, table.weights, duration_s=30.0)
    ts = np.random.default_rng(3).uniform(0, 30, 500)
    got = np.array([table.gain_at(t) for t in ts])
    assert np.abs(got - truth(ts)).max() < 1e-6
