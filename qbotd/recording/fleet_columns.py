"""What a fleet looks like in Rerun: each robot's path, reference, errors, commands and events.

Entities, one subtree per robot under ``robots/<id>/``: ``pose`` (the estimated x, y a
state, with its ``seq`` and ``mode`` in the same chunk), ``reference`` (the nominal x*, y*),
``error`` (ex, ey, etheta), ``u`` (v, omega) and ``events`` (text logs). Every row is placed
on the ``stamp`` timeline (the daemons' monotonic stamps, s: one clock on one machine) and
on ``trajectory_time`` (each robot's own run time). The robot id comes from a checked zenoh
key chunk (qbotd.telemetry.keys), so it is a safe entity path part.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np
import pyarrow as pa
import rerun as rr

from qbotd.recording import fastcols
from qbotd.recording.blueprint import TIMELINE as RUN_TIMELINE
from qbotd.runtime.records import Event, TickState

__all__ = ["FLEET_TIMELINE", "ROOT", "log_robot_static", "robot_path", "send_events", "send_states"]

FLEET_TIMELINE: Final = "stamp"
ROOT: Final = "robots"
# one colour per robot, in the order they appear (then round again)
_PALETTE: Final = (
    (30, 120, 230), (230, 90, 30), (40, 170, 80), (170, 60, 200),
    (220, 180, 20), (20, 180, 190), (200, 40, 90), (110, 110, 110),
)  # fmt: skip
_FAULT_KINDS: Final = frozenset(
    {"fault", "estop", "error", "overrun", "pose_lost", "recording_failed", "separation"}
)
_COLUMNS: Final = 13  # stamp, t, pose(3), nominal(3), error(3), u(2)


def robot_path(robot_id: str) -> str:
    """The entity subtree of ``robot_id``."""
    return f"{ROOT}/{robot_id}"


def log_robot_static(stream: rr.RecordingStream, robot_id: str, index: int) -> None:
    """A robot's static part: its colours (``index``: the order it appeared) and series names."""
    base = robot_path(robot_id)
    colour = _PALETTE[index % len(_PALETTE)]
    faint = tuple((c + 2 * 230) // 3 for c in colour)
    stream.log(f"{base}/pose", rr.Points2D.from_fields(colors=[colour], radii=[0.006]),
               static=True)  # fmt: skip
    stream.log(f"{base}/reference", rr.Points2D.from_fields(colors=[faint], radii=[0.003]),
               static=True)  # fmt: skip
    stream.log(f"{base}/error", rr.SeriesLines(names=["ex", "ey", "etheta"]), static=True)
    stream.log(f"{base}/u", rr.SeriesLines(names=["v", "omega"]), static=True)


def _rows(states: Sequence[TickState]) -> np.ndarray:
    """The states as one N x 13 float64 array (one pass, one allocation)."""
    return np.array(
        [(s.stamp_s, s.t_s, *s.pose, *s.nominal, *s.error, *s.u) for s in states],
        dtype=np.float64,
    ).reshape(-1, _COLUMNS)


def send_states(stream: rr.RecordingStream, robot_id: str, states: Sequence[TickState]) -> None:
    """A batch of one robot's states as columns: one chunk per entity and batch."""
    base = robot_path(robot_id)
    rows = _rows(states)
    indexes = [
        rr.TimeColumn(FLEET_TIMELINE, duration=rows[:, 0]),
        rr.TimeColumn(RUN_TIMELINE, duration=rows[:, 1]),
    ]
    # columns built straight from the arrays (qbotd.recording.fastcols)
    extra = fastcols.any_values(
        seq=pa.array([s.seq for s in states], pa.int64()), mode=pa.array([s.mode for s in states])
    )
    stream.send_columns(f"{base}/pose", indexes=indexes,
                        columns=[fastcols.points2d(rows[:, 2:4]), *extra])  # fmt: skip
    stream.send_columns(f"{base}/reference", indexes=indexes,
                        columns=[fastcols.points2d(rows[:, 5:7])])  # fmt: skip
    stream.send_columns(f"{base}/error", indexes=indexes,
                        columns=[fastcols.scalars(rows[:, 8:11])])  # fmt: skip
    stream.send_columns(f"{base}/u", indexes=indexes,
                        columns=[fastcols.scalars(rows[:, 11:13])])  # fmt: skip


def send_events(stream: rr.RecordingStream, robot_id: str, events: Sequence[Event]) -> None:
    """A batch of one robot's events as text logs at their stamps (faults as warnings)."""
    indexes = [
        rr.TimeColumn(FLEET_TIMELINE, duration=np.array([e.stamp_s for e in events])),
        rr.TimeColumn(RUN_TIMELINE, duration=np.array([e.t_s for e in events])),
    ]
    levels = [
        rr.TextLogLevel.WARN if e.kind in _FAULT_KINDS else rr.TextLogLevel.INFO for e in events
    ]
    text = [f"[{e.kind}] {e.detail}" for e in events]
    stream.send_columns(f"{robot_path(robot_id)}/events", indexes=indexes,
                        columns=rr.TextLog.columns(text=text, level=levels))  # fmt: skip
