"""The event message read back for the fleet recorder (the state's decoder is telemetry's)."""

from __future__ import annotations

import math
from typing import Final

from qbotd.runtime.records import Event
from qbotd.telemetry import TelemetryError
from qbotd.telemetry.schema import decode_map

__all__ = ["UNDECODABLE", "decode_event"]

# what a payload that does not decode may raise (decode_map turns msgpack's errors into the
# first; the others are there so that no payload can end a recording)
UNDECODABLE: Final = (TelemetryError, ValueError, TypeError, OverflowError, RecursionError)


def decode_event(payload: bytes) -> Event:
    """Decode a ``qbot/<id>/event`` message; TelemetryError when a field is missing or wrong."""
    msg = decode_map(payload)
    kind, stamp, detail, t = msg.get("kind"), msg.get("stamp"), msg.get("detail"), msg.get("t", 0.0)
    if not isinstance(kind, str) or not isinstance(detail, str):
        raise TelemetryError("event fields 'kind' and 'detail' must be strings")
    numbers: list[float] = []
    for name, value in (("stamp", stamp), ("t", t)):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TelemetryError(f"event field {name!r} must be a number")
        if not math.isfinite(value):
            raise TelemetryError(f"event field {name!r} must be finite")
        numbers.append(float(value))
    return Event(kind=kind, stamp_s=numbers[0], detail=detail, t_s=numbers[1])
