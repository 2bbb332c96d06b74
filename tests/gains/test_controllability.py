"""Controllability Gramian: the thesis's rank-3 conclusion, a closed form, a degenerate path."""

from __future__ import annotations

import numpy as np

from gains import Circle, Line
from gains.controllability import controllability_gramian


def test_circle_is_controllable_as_the_thesis_found() -> None:
    for radius, period in [(0.5, 9.0), (0.2, 3.6), (1.25, 22.0)]:
        report = controllability_gramian(Circle(radius, period), 0.0, 3 * period)
        assert report.rank == 3 and report.controllable
        assert report.smallest_singular_value > 1.0


def test_short_interval_is_still_full_rank() -> None:
    assert controllability_gramian(Circle(0.5, 9.0), 2.0, 2.05).rank == 3


def test_straight_line_matches_closed_form() -> None:
    v, horizon = 0.3, 4.0
    report = controllability_gramian(Line(v), 0.0, horizon)
    expected = np.array(
        [[horizon, 0, 0], [0, v**2 * horizon**3 / 3, v * horizon**2 / 2], [0, v * horizon**2 / 2, horizon]]
    )
    np.testing.assert_allclose(report.gramian, expected, rtol=1e-9, atol=1e-12)


def test_zero_speed_is_not_controllable() -> None:
    report = controllability_gramian(Line(0.0), 0.0, 10.0)
    assert report.rank == 2 and not report.controllable
    assert report.smallest_singular_value < 1e-12
