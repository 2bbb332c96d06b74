"""A recorded run as a table with units in its column names (``qbotd export``).

One row per tick, in tick order; ``t_s`` (trajectory time) first, then ``tick``,
``pose_{x_m,y_m,theta_rad}``,
``nominal_*`` (pose - error), ``error_*``, ``u_v_mps``, ``u_omega_radps``, ``mode``,
``k_11`` .. ``k_23`` (the LQR gain row-major: row 1 gives v, row 2 omega; columns x, y,
theta), ``pose_age_s``, ``lateness_s``, ``compute_s``, ``pose_measured_*``, then every
other recorded series under its entity path (``/`` as ``_``), so a series added to the
recorder is exported without a change here. The values are the telemetry's, the same
float64 numbers, except ``t_s`` (the recording's timeline holds whole nanoseconds) and
``nominal_*`` (pose - error, one rounding); the telemetry's ``stamp`` (the daemon's
monotonic clock) is not recorded. Recordings older than the exact values
(qbotd.recording.runmeta) have no ``mode`` and their pose is the plotted float32 one
(heading unwrapped from its arrow).

    from qbotd.analysis.export import run_table, events_table
    table = run_table("runs/qbot-....rrd")      # a pyarrow.Table
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Final

import numpy as np
import pyarrow as pa

from qbotd.recording.reader import ReadError, RecordingTables, read_tables
from qbotd.recording.runmeta import MODE_COMPONENT, MODES, STATE_COMPONENT, STATE_NAMES

__all__ = [
    "FORMATS", "ExportError", "ReadError", "check_output", "events_table", "run_table",
    "tick_table", "write_table",
]  # fmt: skip

FORMATS: Final = (".parquet", ".csv")
_AXES: Final = (("x", "x_m"), ("y", "y_m"), ("theta", "theta_rad"))
_GAINS: Final = ("k_v_x", "k_v_y", "k_v_theta", "k_omega_x", "k_omega_y", "k_omega_theta")
# recorded series -> exported name, in the export's order (after t_s, tick, stamp, pose...)
_RENAMED: Final = {
    "error/ex": "error_x_m", "error/ey": "error_y_m", "error/etheta": "error_theta_rad",
    "u/v": "u_v_mps", "u/omega": "u_omega_radps",
    **{f"gains/{g}": f"k_{1 + i // 3}{1 + i % 3}" for i, g in enumerate(_GAINS)},
    "timing/pose_age_s": "pose_age_s", "timing/lateness_s": "lateness_s",
    "timing/compute_s": "compute_s",
    **{f"pose_measured/{a}": f"pose_measured_{u}" for a, u in _AXES},
}  # fmt: skip
# qbotd.recording.runmeta's exact values, as the reader names them
_STATE: Final = tuple(f"xy/actual/{STATE_COMPONENT}/{i}" for i in range(len(STATE_NAMES)))
_EXACT: Final = dict(zip(STATE_NAMES, _STATE, strict=True))
_MODE: Final = f"xy/actual/{MODE_COMPONENT}"
# the plotting copies of the pose, and what the export builds itself
_CONSUMED: Final = frozenset({
    "tick", "trajectory_time_s", "xy/actual/x", "xy/actual/y", "xy/robot/x0", "xy/robot/y0",
    "xy/robot/dx", "xy/robot/dy", _MODE, *_STATE,
})  # fmt: skip


class ExportError(ValueError):
    """The output cannot be written (its format or its place); one line."""


def run_table(path: Path | str) -> pa.Table:
    """The recording at ``path`` as one row per tick (see the module); raises ReadError."""
    return tick_table(read_tables(path))


def events_table(path: Path | str) -> pa.Table:
    """The recording's events: ``t_s``, ``level``, ``kind``, ``detail``."""
    events: pa.Table = read_tables(path).events
    return events


def tick_table(rec: RecordingTables) -> pa.Table:
    """The export's columns from a recording already read."""
    raw = rec.ticks
    have = set(raw.column_names)

    def col(name: str) -> np.ndarray:
        values: np.ndarray = raw.column(name).to_numpy(zero_copy_only=False)
        return np.asarray(values, dtype=np.float64)

    out: dict[str, Any] = {}
    out["t_s"] = _t_s(raw)
    out["tick"] = raw.column("tick")
    pose = _pose(raw, have, col)
    for i, (_, unit) in enumerate(_AXES):
        out[f"pose_{unit}"] = pose[:, i]
    errors = [f"error/e{a}" for a, _ in _AXES]
    if all(e in have for e in errors):
        for i, ((_, unit), e) in enumerate(zip(_AXES, errors, strict=True)):
            out[f"nominal_{unit}"] = pose[:, i] - col(e)
    for name, renamed in _RENAMED.items():
        if name in have:
            out[renamed] = raw.column(name)
        if renamed == "u_omega_radps" and _MODE in have:
            out["mode"] = _modes(raw.column(_MODE), rec.meta)
    for name in raw.column_names:
        if name not in _RENAMED and name not in _CONSUMED:
            out[name.replace("/", "_")] = raw.column(name)
    return pa.table(out)


def _t_s(raw: pa.Table) -> np.ndarray:
    t: np.ndarray = raw.column("trajectory_time_s").to_numpy(zero_copy_only=False)
    return t


def _pose(raw: pa.Table, have: set[str], col: Any) -> np.ndarray:
    exact = [_EXACT[f"pose_{u}"] for _, u in _AXES]
    if all(e in have for e in exact):
        return np.column_stack([col(e) for e in exact])
    n = raw.num_rows
    if not {"xy/actual/x", "xy/robot/dx"} <= have:
        return np.full((n, 3), np.nan)
    theta = np.arctan2(col("xy/robot/dy"), col("xy/robot/dx"))
    good = np.isfinite(theta)
    theta[good] = np.unwrap(theta[good])
    return np.column_stack((col("xy/actual/x"), col("xy/actual/y"), theta))


def _modes(codes: Any, meta: dict[str, Any] | None) -> pa.Array:
    names = meta.get("modes") if meta else None
    names = names if isinstance(names, list) else list(MODES)
    values = codes.to_numpy(zero_copy_only=False)
    return pa.array([names[int(c)] if not _missing(c) and int(c) < len(names) else None
                     for c in values], pa.string())  # fmt: skip


def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def write_table(table: pa.Table, out: Path) -> None:
    """Write ``table`` as Parquet (pyarrow) or CSV (the standard library), by the suffix."""
    check_output(out)
    suffix = out.suffix.lower()
    try:
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            pq.write_table(table, out)
        else:
            _write_csv(table, out)
    except OSError as exc:
        raise ExportError(f"cannot write {out}: {exc.strerror or exc}") from None


def _write_csv(table: pa.Table, out: Path) -> None:
    """CSV with a header row; floats as repr (round-trip exact), nulls and NaN empty."""
    columns = [table.column(i).to_pylist() for i in range(table.num_columns)]
    with open(out, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(table.column_names)
        for row in zip(*columns, strict=True):
            writer.writerow(["" if _missing(v) else v for v in row])


def check_output(out: Path) -> None:
    """Raise ExportError before any work for an output of an unknown format."""
    if out.suffix.lower() not in FORMATS:
        raise ExportError(f"{out}: unknown format {out.suffix or '(no suffix)'!r}; "
                          f"name the file .parquet or .csv")  # fmt: skip

