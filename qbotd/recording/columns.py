"""What a run looks like in Rerun: the static reference, per-tick columns, events as text logs.

Entities: ``xy/reference`` (static), ``xy/actual``, ``xy/robot``, ``error/*``, ``u/*``,
``gains/*``, ``timing/{pose_age_s,lateness_s,compute_s}`` (one value per tick, the same
values as the zenoh state samples), ``events``.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import rerun as rr

from qbotd.recording.blueprint import TIMELINE
from qbotd.records import Event, TickRecord

__all__ = ["GAIN_NAMES", "log_event", "log_static", "send_ticks"]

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


def send_ticks(stream: rr.RecordingStream, ticks: list[TickRecord]) -> None:
    """A batch of ticks as columns on the trajectory-time and tick timelines."""
    indexes = [
        rr.TimeColumn(TIMELINE, duration=np.array([r.t_s for r in ticks])),
        rr.TimeColumn("tick", sequence=np.array([r.seq for r in ticks])),
    ]
    pose = np.array([r.pose for r in ticks], dtype=np.float64)
    error = np.array([r.error for r in ticks], dtype=np.float64)
    u = np.array([r.u for r in ticks], dtype=np.float64)
    gains = np.array([r.gains for r in ticks], dtype=np.float64)
    timing = np.array([(r.pose_age_s, r.lateness_s, r.compute_s) for r in ticks])
    stream.send_columns(
        "xy/actual", indexes=indexes, columns=rr.Points2D.columns(positions=pose[:, :2])
    )
    heading = 0.08 * np.column_stack((np.cos(pose[:, 2]), np.sin(pose[:, 2])))
    stream.send_columns(
        "xy/robot", indexes=indexes,
        columns=rr.Arrows2D.columns(origins=pose[:, :2], vectors=heading),
    )  # fmt: skip
    columns = {
        "error/ex": error[:, 0], "error/ey": error[:, 1], "error/etheta": error[:, 2],
        "u/v": u[:, 0], "u/omega": u[:, 1],
        "timing/pose_age_s": timing[:, 0], "timing/lateness_s": timing[:, 1],
        "timing/compute_s": timing[:, 2],
        **{f"gains/{name}": gains[:, i] for i, name in enumerate(GAIN_NAMES)},
    }  # fmt: skip
    for entity, values in columns.items():
        stream.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(scalars=values))


def log_event(stream: rr.RecordingStream, ev: Event) -> None:
    """One event as a text log line at its trajectory time (faults as warnings)."""
    stream.set_time(TIMELINE, duration=ev.t_s)
    level = rr.TextLogLevel.WARN if ev.kind in _FAULT_KINDS else rr.TextLogLevel.INFO
    stream.log("events", rr.TextLog(f"[{ev.kind}] {ev.detail}", level=level))
