"""What a run looks like in Rerun: the static reference, per-tick columns, events as text logs.

Entities: ``xy/reference`` (static), ``xy/actual``, ``xy/robot``, ``error/*``, ``u/*``,
``gains/*``, ``timing/{pose_age_s,lateness_s,compute_s}`` (one value per tick, the same
values as the zenoh state samples), ``pose_measured`` (three values per tick: the raw
mocap x, y, theta beside the filtered ``xy/actual``; NaN when none), ``events``.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import rerun as rr

from qbotd.recording import fastcols
from qbotd.recording.blueprint import TIMELINE
from qbotd.recording.runmeta import state_columns
from qbotd.runtime.records import Event, TickRecord

__all__ = ["GAIN_NAMES", "ROW_LAYOUT", "log_event", "log_static", "send_ticks", "tick_rows"]

GAIN_NAMES: Final = ("k_v_x", "k_v_y", "k_v_theta", "k_omega_x", "k_omega_y", "k_omega_theta")
_FAULT_KINDS: Final = frozenset(
    {"fault", "estop", "error", "overrun", "pose_lost", "recording_failed"}
)


def log_static(stream: rr.RecordingStream, reference: np.ndarray) -> None:
    """The static part of a recording: the reference path and the series' names."""
    stream.log("xy/reference", rr.LineStrips2D([reference], colors=[(120, 120, 120)],
                                               radii=[0.004]), static=True)  # fmt: skip
    stream.log("xy/actual", rr.Points2D.from_fields(colors=[(30, 120, 230)], radii=[0.005]),
               static=True)  # fmt: skip
    for name in ("ex", "ey", "etheta"):
        stream.log(f"error/{name}", rr.SeriesLines(names=[name]), static=True)
    for name in ("v", "omega"):
        stream.log(f"u/{name}", rr.SeriesLines(names=[name]), static=True)
    for name in GAIN_NAMES:
        stream.log(f"gains/{name}", rr.SeriesLines(names=[name]), static=True)
    for name in ("pose_age_s", "lateness_s", "compute_s"):
        stream.log(f"timing/{name}", rr.SeriesLines(names=[name]), static=True)
    stream.log("pose_measured", rr.SeriesLines(names=["x", "y", "theta"]), static=True)


# tick_rows' columns: the TickRecord field of each run of columns and how many it fills, in
# order (tests/recording/test_tick_fields.py holds this to TickRecord and tick_rows). Of the
# other fields, mode rides with the positions (state_columns); stamp_s and nominal are not
# recorded (qbotd.recording.runmeta; the reference path is static).
ROW_LAYOUT: Final = (
    ("t_s", 1), ("seq", 1), ("pose", 3), ("error", 3), ("u", 2), ("gains", 6),
    ("pose_age_s", 1), ("lateness_s", 1), ("compute_s", 1), ("pose_measured", 3),
)  # fmt: skip
_AT: Final = {
    name: sum(n for _, n in ROW_LAYOUT[:i]) for i, (name, _) in enumerate(ROW_LAYOUT)
}
_SCALAR_COLUMNS: Final = (
    *((f"error/{name}", _AT["error"] + i) for i, name in enumerate(("ex", "ey", "etheta"))),
    *((f"u/{name}", _AT["u"] + i) for i, name in enumerate(("v", "omega"))),
    *((f"gains/{name}", _AT["gains"] + i) for i, name in enumerate(GAIN_NAMES)),
    *((f"timing/{name}", _AT[name]) for name in ("pose_age_s", "lateness_s", "compute_s")),
)

_MEASURED: Final = slice(_AT["pose_measured"], _AT["pose_measured"] + 3)


def tick_rows(ticks: list[TickRecord]) -> np.ndarray:
    """The ticks as one N x 22 float64 array, the columns of ``ROW_LAYOUT``: t_s, seq,
    pose(3), error(3), u(2), gains(6), pose_age_s, lateness_s, compute_s, pose_measured(3)
    (one pass, one allocation)."""
    return np.array(
        [(r.t_s, r.seq, *r.pose, *r.error, *r.u, *r.gains, r.pose_age_s, r.lateness_s,
          r.compute_s, *r.pose_measured) for r in ticks],
        dtype=np.float64,
    )  # fmt: skip


def send_ticks(stream: rr.RecordingStream, ticks: list[TickRecord]) -> None:
    """A batch of ticks as columns on the trajectory-time and tick timelines: one chunk per
    entity, so the longer the batch, the fewer chunk headers per tick."""
    rows = tick_rows(ticks)
    indexes = [
        rr.TimeColumn(TIMELINE, duration=rows[:, 0]),
        rr.TimeColumn("tick", sequence=np.array([r.seq for r in ticks], dtype=np.int64)),
    ]
    pose = _AT["pose"]
    xy = rows[:, pose : pose + 2]
    # the exact stamp, pose and mode ride in the same chunk (qbotd.recording.runmeta)
    state = state_columns(ticks)
    # columns built straight from the arrays (qbotd.recording.fastcols: rerun's archetype
    # helpers cost 40-240 us a call, and this sends 17 chunks a batch)
    stream.send_columns("xy/actual", indexes=indexes, columns=[fastcols.points2d(xy), *state])
    theta = rows[:, pose + 2]
    heading = 0.08 * np.column_stack((np.cos(theta), np.sin(theta)))
    stream.send_columns("xy/robot", indexes=indexes, columns=fastcols.arrows2d(xy, heading))
    by_column = rows.T.copy()  # each scalar column contiguous, in one copy
    for entity, i in _SCALAR_COLUMNS:
        stream.send_columns(entity, indexes=indexes, columns=[fastcols.scalars(by_column[i])])
    stream.send_columns(
        "pose_measured", indexes=indexes, columns=[fastcols.scalars(rows[:, _MEASURED])]
    )


def log_event(stream: rr.RecordingStream, ev: Event) -> None:
    """One event as a text log line at its trajectory time (faults as warnings)."""
    stream.set_time(TIMELINE, duration=ev.t_s)
    level = rr.TextLogLevel.WARN if ev.kind in _FAULT_KINDS else rr.TextLogLevel.INFO
    stream.log("events", rr.TextLog(f"[{ev.kind}] {ev.detail}", level=level))
