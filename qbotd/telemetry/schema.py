"""msgpack encoding of the telemetry messages (documented in SCHEMA.md; one function per type)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final

import msgpack

from qbotd.runtime.records import Event, TickRecord, TickState
from qbotd.telemetry.errors import TelemetryError

__all__ = [
    "SCHEMA_VERSION",
    "STATE_KEYS",
    "StateSample",
    "Status",
    "decode_map",
    "decode_state",
    "encode_event",
    "encode_status",
    "encode_tick",
]

SCHEMA_VERSION: Final = 1
MAX_MESSAGE_BYTES: Final = 64 * 1024


# Each TickRecord field's key in the state message, in the message's order (SCHEMA.md,
# "state"): the scalars lose their unit suffix there. encode_tick and stateenc.encode_state
# write these keys; tests/telemetry/test_state_fields.py holds them to TickRecord.
STATE_KEYS: Final = {
    "seq": "seq", "t_s": "t", "stamp_s": "stamp", "pose": "pose", "nominal": "nominal",
    "error": "error", "u": "u", "mode": "mode", "gains": "gains", "pose_age_s": "pose_age",
    "lateness_s": "lateness", "compute_s": "compute", "pose_measured": "pose_measured",
}  # fmt: skip


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def encode_tick(rec: TickRecord) -> bytes:
    """``qbot/<id>/state`` payload: one map per control tick."""
    payload: bytes = msgpack.packb(
        {
            "seq": rec.seq,
            "t": rec.t_s,
            "stamp": rec.stamp_s,
            "pose": list(rec.pose),
            "nominal": list(rec.nominal),
            "error": list(rec.error),
            "u": list(rec.u),
            "mode": rec.mode,
            "gains": list(rec.gains),
            "pose_age": _finite_or_none(rec.pose_age_s),
            "lateness": rec.lateness_s,
            "compute": rec.compute_s,
            "pose_measured": list(rec.pose_measured),
        },
        use_bin_type=True,
    )
    return payload


def encode_event(ev: Event) -> bytes:
    """``qbot/<id>/event`` payload."""
    payload: bytes = msgpack.packb(
        {"kind": ev.kind, "stamp": ev.stamp_s, "detail": ev.detail, "t": ev.t_s},
        use_bin_type=True,
    )
    return payload


@dataclass(frozen=True, slots=True)
class Status:
    """What the daemon reports on ``qbot/<id>/status``.

    mode: run mode ("idle", "running", ...); pose_age_s: age of the latest pose (None: none yet);
    table: path of the loaded gain table (None: none); loop: loop statistics by name
    (e.g. rate_hz, lateness_p99_s, overruns, ticks); drivers: health by driver name
    (e.g. {"base": "ok", "pose": "stale 0.31 s"}); extra: anything else worth showing,
    values msgpack-encodable.
    """

    mode: str
    pose_age_s: float | None = None
    table: str | None = None
    loop: Mapping[str, float | int] = field(default_factory=dict)
    drivers: Mapping[str, str] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)


def encode_status(status: Status, *, robot_id: str, telemetry: Mapping[str, int]) -> bytes:
    """``qbot/<id>/status`` reply payload; ``telemetry`` carries the publisher's counters."""
    pose_age = status.pose_age_s
    payload: bytes = msgpack.packb(
        {
            "schema": SCHEMA_VERSION,
            "robot": robot_id,
            "mode": status.mode,
            "pose_age": None if pose_age is None else _finite_or_none(pose_age),
            "table": status.table,
            "loop": dict(status.loop),
            "drivers": dict(status.drivers),
            "telemetry": dict(telemetry),
            **{k: v for k, v in status.extra.items() if k not in _STATUS_KEYS},
        },
        use_bin_type=True,
    )
    return payload


_STATUS_KEYS: Final = frozenset(
    {"schema", "robot", "mode", "pose_age", "table", "loop", "drivers", "telemetry"}
)


def decode_map(payload: bytes) -> dict[str, Any]:
    """Decode a msgpack map with string keys; raise TelemetryError naming what is wrong."""
    if len(payload) > MAX_MESSAGE_BYTES:
        raise TelemetryError(f"message of {len(payload)} bytes exceeds {MAX_MESSAGE_BYTES}")
    try:
        value = msgpack.unpackb(payload, raw=False, use_list=True, strict_map_key=True)
    except (ValueError, TypeError, msgpack.UnpackException) as exc:
        raise TelemetryError(f"payload is not valid msgpack: {exc}") from exc
    if not isinstance(value, dict):
        raise TelemetryError(f"payload must be a msgpack map, got {type(value).__name__}")
    return value


@dataclass(frozen=True, slots=True)
class StateSample(TickState):
    """A decoded ``qbot/<id>/state`` message (what subscribers such as ``qbotctl watch`` use):
    the tick's state fields (:class:`qbotd.runtime.records.TickState`); the gains and the
    timing stay in the message."""


def _floats(msg: Mapping[str, Any], name: str, n: int) -> tuple[float, ...]:
    value = msg.get(name)
    if not isinstance(value, list) or len(value) != n:
        raise TelemetryError(f"state field {name!r} must be a list of {n} numbers")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise TelemetryError(f"state field {name!r} must hold numbers")
    return tuple(float(v) for v in value)


def decode_state(payload: bytes) -> StateSample:
    """Decode and check a state message; raise TelemetryError when a field is missing or wrong."""
    msg = decode_map(payload)
    seq, t, stamp, mode = msg.get("seq"), msg.get("t"), msg.get("stamp"), msg.get("mode")
    if not isinstance(seq, int) or isinstance(seq, bool):
        raise TelemetryError("state field 'seq' must be an int")
    if not isinstance(t, int | float) or not isinstance(stamp, int | float):
        raise TelemetryError("state fields 't' and 'stamp' must be numbers")
    if not isinstance(mode, str):
        raise TelemetryError("state field 'mode' must be a string")
    pose, nominal, error = (_floats(msg, k, 3) for k in ("pose", "nominal", "error"))
    u = _floats(msg, "u", 2)
    return StateSample(
        seq=seq,
        t_s=float(t),
        stamp_s=float(stamp),
        pose=(pose[0], pose[1], pose[2]),
        nominal=(nominal[0], nominal[1], nominal[2]),
        error=(error[0], error[1], error[2]),
        u=(u[0], u[1]),
        mode=mode,
    )
