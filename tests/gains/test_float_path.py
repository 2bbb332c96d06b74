"""The loop's plain-float lookups equal the array forms they shortcut (bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from gains import Circle, FigureEight, GainTable, build_table


@pytest.fixture(scope="module")
def figure8_table() -> GainTable:
    return build_table(FigureEight(0.8, 20.0), duration_s=10.0, dt_s=0.01)


def _times(table: GainTable, n: int = 400) -> list[float]:
    rng = np.random.default_rng(7)
    grid = [0.0, table.duration, table.dt_s, table.duration - 1e-12]
    return grid + [float(t) for t in rng.uniform(0.0, table.duration, n)]


@pytest.mark.parametrize("kind", ["circle", "figure8"])
def test_gains_at_equals_gain_at(
    kind: str, default_table: GainTable, figure8_table: GainTable
) -> None:
    table = default_table if kind == "circle" else figure8_table
    for t in _times(table):
        assert table.gains_at(t) == tuple(table.gain_at(t).reshape(6).tolist())


@pytest.mark.parametrize("kind", ["circle", "figure8"])
def test_nominal_floats_equal_nominal_at(
    kind: str, default_table: GainTable, figure8_table: GainTable
) -> None:
    table = default_table if kind == "circle" else figure8_table
    for t in _times(table, 100):
        x_arr, u_arr = table.nominal_at(t)
        x, u = table.nominal_floats_at(t)
        assert x == tuple(x_arr.tolist()) and u == tuple(u_arr.tolist())
        assert all(type(v) is float for v in (*x, *u))


def test_float_lookups_keep_the_bounds(default_table: GainTable) -> None:
    with pytest.raises(ValueError, match="outside"):
        default_table.gains_at(default_table.duration + 0.01)
    with pytest.raises(ValueError, match="finite"):
        default_table.nominal_floats_at(float("nan"))


def test_circle_closed_form_matches_the_generic_path() -> None:
    circle = Circle(0.5, 9.0)
    for t in (0.0, 1.3, 8.99, 26.5):
        x, u = circle.state_input_floats(t)
        x_generic, u_generic = super(Circle, circle).state_input_floats(t)
        assert x == pytest.approx(x_generic, abs=1e-12)
        assert u == pytest.approx(u_generic, abs=1e-12)
