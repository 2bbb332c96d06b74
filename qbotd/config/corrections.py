"""Input corrections per gain table (``[[corrections]]``) and the online speed estimator
(``[online_calibration]``).

The thesis tuned its input correction gains per circle (Table 3: v scaled by 0.675 for
r = 0.2 m, 0.83 for 0.5, 0.875 for 1.0, 0.90 for 1.25). Each ``[[corrections]]`` entry
names the tables it is for, by ``table`` (a table spec as given to ``--table`` or
``load``, or the table's own name: ``circle_r0.5_T9`` matches
``builtin:circle_r0.5_T9`` and ``tables/circle_r0.5_T9.npz``) or, for circles, by
radius (``radius_min_m <= r < radius_max_m``). The first entry naming the table wins,
else the first whose radius range holds it, else ``[run]``'s ``v_correction`` and
``omega_correction``: the fallback (and what ``qbotd calibrate`` writes). The actuation
latency stays in ``[control]``: it is the robot's, the same on every table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import PurePath

from gains import GainTable
from qbotd.config.control import RunSection
from qbotd.config.errors import require as _require
from qbotd.control.controller import ControlParams
from qbotd.control.table_source import BUILTIN_PREFIX

__all__ = ["CorrectionEntry", "OnlineCalibrationSection", "control_params", "correction_for"]


@dataclass(frozen=True)
class CorrectionEntry:
    """One ``[[corrections]]`` entry: which tables (``table``, or a radius range for
    circles: ``radius_min_m`` <= r < ``radius_max_m``; 0 and 0 for none) and their
    corrections, as [run]'s."""

    table: str = ""
    radius_min_m: float = 0.0
    radius_max_m: float = 0.0
    v_correction: float = 1.0
    omega_correction: float = 1.0

    def check(self, key: str) -> None:
        """Validate the values."""
        by_radius = self.radius_max_m > 0.0
        _require(
            bool(self.table) != by_radius,
            f"{key}",
            "names its tables either by table or by radius_min_m/radius_max_m, not both "
            "nor neither",
        )
        _require(
            self.radius_min_m >= 0.0 and (not by_radius or self.radius_min_m < self.radius_max_m),
            f"{key}.radius_min_m",
            "must be >= 0 and below radius_max_m",
        )
        _require(0.0 < self.v_correction <= 2.0, f"{key}.v_correction", "must be in (0, 2]")
        _require(0.0 < self.omega_correction <= 2.0, f"{key}.omega_correction", "must be in (0, 2]")

    def names(self, table_name: str) -> bool:
        """Whether this entry names the table ``table_name`` (a spec) by name."""
        if not self.table or not table_name:
            return False
        return self.table == table_name or self.table == _short_name(table_name)

    def holds(self, radius_m: float) -> bool:
        """Whether this entry's radius range holds a circle of ``radius_m``."""
        return self.radius_max_m > 0.0 and self.radius_min_m <= radius_m < self.radius_max_m


def _short_name(spec: str) -> str:
    if spec.startswith(BUILTIN_PREFIX):
        return spec.removeprefix(BUILTIN_PREFIX)
    return PurePath(spec).stem


def _radius_m(table: GainTable) -> float:
    if table.reference.kind != "circle":
        return math.nan
    return float(table.reference.params().get("radius_m", math.nan))


def correction_for(
    entries: Sequence[CorrectionEntry], run: RunSection, table: GainTable, table_name: str
) -> tuple[float, float, str]:
    """(v_correction, omega_correction, where from) for ``table`` loaded as ``table_name``."""
    for i, entry in enumerate(entries):
        if entry.names(table_name):
            return entry.v_correction, entry.omega_correction, f"corrections[{i}]"
    radius_m = _radius_m(table)
    for i, entry in enumerate(entries):
        if math.isfinite(radius_m) and entry.holds(radius_m):
            return entry.v_correction, entry.omega_correction, f"corrections[{i}]"
    return run.v_correction, run.omega_correction, "run"


def control_params(
    entries: Sequence[CorrectionEntry], run: RunSection, table: GainTable, table_name: str
) -> ControlParams:
    """The control law's parameters for ``table``: its corrections and [run]'s limits."""
    v_corr, w_corr, _ = correction_for(entries, run, table, table_name)
    return ControlParams(
        v_correction=v_corr,
        omega_correction=w_corr,
        max_wheel_speed_mps=run.max_wheel_speed_mps,
        wheel_base_m=run.wheel_base_m,
    )


@dataclass(frozen=True)
class OnlineCalibrationSection:
    """[online_calibration]: adapt the forward-speed correction during a run (off by
    default). Every ``window_s`` of measured poses the travel is compared with the
    commanded travel (shifted by [control] actuation_latency_s); the ratio, averaged
    over ``time_constant_s``, is the robot's speed scale once ``min_travel_m`` has been
    commanded, and the correction becomes its inverse, kept within ``max_change`` (a
    fraction) of the configured one."""

    enabled: bool = False
    window_s: float = 0.25
    time_constant_s: float = 3.0
    min_travel_m: float = 0.3
    max_change: float = 0.3

    def check(self, key: str) -> None:
        """Validate the values."""
        _require(0.02 <= self.window_s <= 2.0, f"{key}.window_s", "must be in [0.02, 2] s")
        _require(
            self.window_s <= self.time_constant_s <= 600.0,
            f"{key}.time_constant_s",
            "must be in [window_s, 600] s",
        )
        _require(self.min_travel_m > 0.0, f"{key}.min_travel_m", "must be > 0")
        _require(0.0 < self.max_change < 1.0, f"{key}.max_change", "must be in (0, 1)")
