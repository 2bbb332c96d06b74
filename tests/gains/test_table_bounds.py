"""Intact but absurd tables: re-sealed files with impossible metadata or gains are refused.

The seal is a checksum anyone can recompute, so each case here edits a real table and seals
it again (``gains.sealed.write_sealed``), as an attacker or a buggy tool could; the loader
must refuse it with a TableError naming the field.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gains import Circle, FigureEight, GainTable, TableError, build_table, load_table, save_table
from gains.sealed import write_sealed
from gains.tablefile import _ARRAYS

Meta = dict[str, Any]
Arrays = dict[str, np.ndarray]


def reseal(source: Path, target: Path, edit: Callable[[Meta, Arrays], None]) -> Path:
    """Copy the table at ``source`` to ``target`` with ``edit`` applied, sealed again."""
    with np.load(source) as npz:
        meta = json.loads(str(npz["meta"][()]))
        arrays = {name: npz[name].copy() for name in _ARRAYS}
    edit(meta, arrays)
    write_sealed(target, meta, arrays)
    return target


def params(**changes: Any) -> Callable[[Meta, Arrays], None]:
    def edit(meta: Meta, _arrays: Arrays) -> None:
        meta["reference"]["params"].update(changes)

    return edit


def scaled(name: str, factor: float) -> Callable[[Meta, Arrays], None]:
    def edit(_meta: Meta, arrays: Arrays) -> None:
        arrays[name] = arrays[name] * factor

    return edit


def poisoned(name: str, value: float) -> Callable[[Meta, Arrays], None]:
    def edit(_meta: Meta, arrays: Arrays) -> None:
        arrays[name][5, 0, 1] = value

    return edit


def meta_key(path: str, value: Any) -> Callable[[Meta, Arrays], None]:
    def edit(meta: Meta, _arrays: Arrays) -> None:
        *parents, last = path.split(".")
        node = meta
        for key in parents:
            node = node[key]
        node[last] = value

    return edit


@pytest.fixture(scope="module")
def short_table(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 4 s thesis circle (quick to check, same shape as the shipped ones)."""
    path = tmp_path_factory.mktemp("bounds") / "circle.npz"
    save_table(build_table(Circle(0.5, 9.0), duration_s=4.0, dt_s=0.01), path)
    return path


CASES = {
    "radius-1e300": (params(radius_m=1e300), r"reference\.params\.radius_m = 1e\+300 m is beyond"),
    "radius-nan": (params(radius_m=float("nan")), r"reference\.params\.radius_m must be finite"),
    "radius-string": (params(radius_m="0.5"), r"reference\.params\.radius_m must be a number"),
    "period-1e9": (params(period_s=1e9), r"reference\.params\.period_s = 1e\+09 s is beyond"),
    "radius-too-fast": (params(radius_m=100.0), r"circle: outer wheel needs"),
    "unknown-param": (params(colour="red"), r"reference\.params\.colour: unknown parameter"),
    "gains-x1e300": (scaled("gains", 1e300), r"gains: \|K\| = 1\.\d+e\+300 at t = 0\.000 s"),
    "gains-x100": (scaled("gains", 100.0), r"gains: differs from its value derived from p"),
    "gains-dot-x1e6": (scaled("gains_dot", 1e6), r"gains_dot: differs"),
    "p-dot-x2": (scaled("p_dot", 2.0), r"p_dot: differs"),
    "gains-nan": (poisoned("gains", float("nan")), r"gains: non-finite values \(first at sample 5\)"),
    "gains-inf": (poisoned("gains", float("inf")), r"gains: non-finite"),
    "p-inf": (poisoned("p", -float("inf")), r"\bp: non-finite"),
    "wheel-speed-5": (meta_key("limits.max_wheel_speed_mps", 5.0), r"limits\.max_wheel_speed_mps = 5"),
    "wheel-speed-0": (meta_key("limits.max_wheel_speed_mps", 0.0), r"limits\.max_wheel_speed_mps must be > 0"),
    "wheel-base-1e300": (meta_key("limits.wheel_base_m", 1e300), r"limits\.wheel_base_m = 1e\+300"),
    "duration-1e9": (meta_key("duration_s", 1e9), r"duration_s = 1e\+09 is outside"),
    "duration-mismatch": (meta_key("duration_s", 3.0), r"duration_s = 3 disagrees with the grid's end 4"),
    "no-limits": (meta_key("limits", None), r"limits must be a table"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_absurd_tables_are_refused_naming_the_field(short_table: Path, tmp_path: Path, case: str) -> None:
    edit, message = CASES[case]
    path = reseal(short_table, tmp_path / f"{case}.npz", edit)
    with pytest.raises(TableError, match=message) as info:
        load_table(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_resealed_unchanged_table_loads(short_table: Path, tmp_path: Path) -> None:
    path = reseal(short_table, tmp_path / "same.npz", lambda _m, _a: None)
    np.testing.assert_array_equal(load_table(path).gains, load_table(short_table).gains)


def test_waypoint_coordinates_are_bounded(tmp_path: Path) -> None:
    from gains import WaypointCurve

    t = np.array([0.0, 2.0, 4.0])
    table = build_table(WaypointCurve(t, np.array([0.0, 0.2, 0.5]), np.array([0.0, 0.1, 0.1])), duration_s=4.0, dt_s=0.02)
    save_table(table, tmp_path / "wp.npz")

    def far(meta: Meta, _arrays: Arrays) -> None:
        meta["reference"]["params"]["x_m"][2] = 5e3

    path = reseal(tmp_path / "wp.npz", tmp_path / "far.npz", far)
    with pytest.raises(TableError, match=r"reference\.params\.x_m\[2\] = 5000 m is beyond ±1000 m"):
        load_table(path)


def test_a_figure_eight_table_round_trips(tmp_path: Path) -> None:
    table: GainTable = build_table(FigureEight(0.6, 20.0), duration_s=5.0, dt_s=0.01)
    save_table(table, tmp_path / "f8.npz")
    np.testing.assert_array_equal(load_table(tmp_path / "f8.npz").gains, table.gains)


@pytest.mark.parametrize(
    ("dt_s", "duration_s", "message"),
    [
        (2.0, 20.0, r"dt_s = 2 is outside \[0\.0001, 1\]"),
        (1.0, 2e5, r"duration_s = 200000 is outside"),
        (1e-4, 8e4, r"duration_s / dt_s = 8e\+08 samples, more than 2e\+06"),
    ],
    ids=["dt-2s", "two-days", "too-many-samples"],
)
def test_build_refuses_what_load_would_refuse(dt_s: float, duration_s: float, message: str) -> None:
    with pytest.raises(TableError, match=message):
        build_table(Circle(0.5, 9.0), duration_s=duration_s, dt_s=dt_s)
