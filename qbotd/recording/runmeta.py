"""What a recording holds beside the plotted series, for export and compare to read back.

``run/meta`` (static, one JSON text): what the run used, ``{"format": 1, "table": spec,
"drive_sink": ..., "pose_source": ..., "config": {section: {key: value}}}`` with the
config sections that shape a run (daemon, run, control, corrections, plant, safety, ...;
not the machine's links, telemetry or recording), as TOML would hold them.

``run/state`` (per tick): four float64 scalars, ``STATE_NAMES`` (the tick's monotonic
stamp and its pose: the plotted ``xy/actual``/``xy/robot`` are float32 and lose the
heading's turns), and ``mode``, the run mode as its index in ``MODES`` (``meta["modes"]``
too), so an export equals the telemetry.

Recordings written before this module have neither (qbotd.recording.reader says what it
does then).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from typing import Any, Final

import numpy as np
import rerun as rr

from qbotd.modes import Mode
from qbotd.recording.blueprint import TIMELINE
from qbotd.records import TickRecord

__all__ = [
    "FORMAT", "META_ENTITY", "MODES", "STATE_ENTITY", "STATE_NAMES", "log_metadata",
    "log_state_names", "run_metadata", "send_state",
]  # fmt: skip

FORMAT: Final = 1
META_ENTITY: Final = "run/meta"
STATE_ENTITY: Final = "run/state"
# sections of the machine, not of the run (and where secrets or paths of keys may live)
STATE_NAMES: Final = ("stamp_s", "pose_x_m", "pose_y_m", "pose_theta_rad")
MODES: Final = tuple(m.value for m in Mode)
UNKNOWN_MODE: Final = 255
_CODES: Final = {name: i for i, name in enumerate(MODES)}
_SKIP: Final = frozenset({"natnet", "kobuki", "telemetry", "recording", "base_dir"})


def run_metadata(config: Any, table_name: str) -> dict[str, Any]:
    """The ``run/meta`` document of a run on ``table_name`` under ``config`` (a Config)."""
    sections: dict[str, Any] = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if f.name in _SKIP:
            continue
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            sections[f.name] = dataclasses.asdict(value)
        elif isinstance(value, tuple) and all(dataclasses.is_dataclass(v) for v in value):
            sections[f.name] = [dataclasses.asdict(v) for v in value]
    meta = {
        "format": FORMAT,
        "modes": list(MODES),
        "table": table_name,
        "drive_sink": config.drive_sink,
        "pose_source": config.pose_source,
        "config": sections,
    }
    # as it reads back: JSON's lists for tuples
    out: dict[str, Any] = json.loads(json.dumps(meta))
    return out


def log_metadata(stream: rr.RecordingStream, meta: Mapping[str, Any]) -> None:
    """Write ``meta`` as the static ``run/meta`` text (once, at the run's start)."""
    stream.log(META_ENTITY, rr.TextDocument(json.dumps(meta, allow_nan=True)), static=True)


def log_state_names(stream: rr.RecordingStream) -> None:
    """The names of ``run/state``'s scalars (static, at the run's start)."""
    stream.log(STATE_ENTITY, rr.SeriesLines(names=list(STATE_NAMES)), static=True)


def send_state(stream: rr.RecordingStream, ticks: Sequence[TickRecord]) -> None:
    """The batch's stamps, float64 poses and mode codes as one ``run/state`` chunk, on the
    timelines of qbotd.recording.columns.send_ticks (one entity: each costs 32 bytes of
    row id and timelines a tick)."""
    values = np.array([(r.t_s, r.stamp_s, *r.pose) for r in ticks], dtype=np.float64)
    codes = np.array([_CODES.get(r.mode, UNKNOWN_MODE) for r in ticks], dtype=np.uint8)
    indexes = [
        rr.TimeColumn(TIMELINE, duration=values[:, 0]),
        rr.TimeColumn("tick", sequence=np.array([r.seq for r in ticks], dtype=np.int64)),
    ]
    columns = [*rr.Scalars.columns(scalars=values[:, 1:]), *rr.AnyValues.columns(mode=codes)]
    stream.send_columns(STATE_ENTITY, indexes=indexes, columns=columns)
