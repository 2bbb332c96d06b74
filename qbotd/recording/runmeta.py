"""What a recording holds beside the plotted series, for export and compare to read back.

``run/meta`` (static, one JSON text): what the run used, ``{"format": 1, "table": spec,
"drive_sink": ..., "pose_source": ..., "config": {section: {key: value}}}`` with the
config sections that shape a run (daemon, run, control, corrections, plant, safety, ...;
not the machine's links, telemetry or recording), as TOML would hold them.

Per tick, beside the ``xy/actual`` positions (same chunk, same rows): ``run_state``, three
float64 values a row, ``STATE_NAMES`` (the pose: the plotted positions and heading arrows
are float32 and lose the heading's turns), and ``run_mode``, the run mode as its index in
``MODES`` (``meta["modes"]`` too), so an export equals the telemetry. 40 bytes a tick with
the tick's monotonic stamp too (the state's ``stamp``) would take a recording over its 600
bytes a tick (qbotd.recording.bench): the stamp is not recorded, 32 are (561 -> 593).

Recordings written before this module have neither (qbotd.recording.reader says what it
does then).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from typing import Any, Final

import numpy as np
import pyarrow as pa
import rerun as rr

from qbotd.control.modes import Mode
from qbotd.recording import fastcols
from qbotd.runtime.records import TickRecord

__all__ = [
    "FORMAT", "META_ENTITY", "MODES", "MODE_COMPONENT", "STATE_COMPONENT", "STATE_NAMES",
    "log_metadata",
    "run_metadata", "state_columns",
]  # fmt: skip

FORMAT: Final = 1
META_ENTITY: Final = "run/meta"
STATE_COMPONENT: Final = "run_state"
MODE_COMPONENT: Final = "run_mode"
# sections of the machine, not of the run (and where secrets or paths of keys may live)
STATE_NAMES: Final = ("pose_x_m", "pose_y_m", "pose_theta_rad")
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


def state_columns(ticks: Sequence[TickRecord]) -> list[Any]:
    """The batch's float64 poses and mode codes as components to send with the
    ``xy/actual`` positions (qbotd.recording.columns.send_ticks): in that chunk they share
    its row ids and timelines (an entity of their own would add 32 bytes a tick)."""
    values = np.array([r.pose for r in ticks], dtype=np.float64)
    codes = np.array([_CODES.get(r.mode, UNKNOWN_MODE) for r in ticks], dtype=np.uint8)
    state = pa.FixedSizeListArray.from_arrays(pa.array(values.ravel()), len(STATE_NAMES))
    return fastcols.any_values(**{STATE_COMPONENT: state, MODE_COMPONENT: pa.array(codes)})
