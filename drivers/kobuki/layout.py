"""The fast decode of the feedback a base repeats every 20 ms (no I/O).

A base sends the same sequence of sub-payloads in almost every packet (the real
firmware's order: basic sensors, docking IR, inertial, cliff, current, raw gyro, GP
input), so the layout of a packet is learned once: one precompiled Struct then reads,
in a single call, what the driver needs from every packet (the basic sensors and the
inertial heading) and skips the rest. A payload matches a layout when its length and the
bytes that define the chain (every id and length, and the gyro's word count) are those
of the layout, so it is exactly a payload the full decoder (drivers.kobuki.feedback)
would read without an unknown or mis-sized sub-payload; only such layouts are learned.
Anything else (version and gain replies, unknown ids, repeated ids) takes the full decode.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from operator import itemgetter
from typing import Any, Final

from drivers.kobuki.feedback import BasicSensors

__all__ = ["Layout", "LayoutCache", "basic_values"]

# Indices into the values a layout unpacks: BasicSensors' fields in order, then (if the
# layout has an inertial block) its heading and rate.
LEFT_ENCODER, RIGHT_ENCODER, LEFT_PWM, RIGHT_PWM = 4, 5, 6, 7
ANGLE, ANGLE_RATE = 12, 13

_BASIC_ID, _INERTIAL_ID, _GYRO_ID = 1, 4, 13
# Sub-payloads a learned layout may hold, with their only valid length (the gyro's is
# checked by its rule); their content is skipped unless named in _READ.
_SIZES: Final = {_BASIC_ID: 15, 3: 3, _INERTIAL_ID: 7, 5: 6, 6: 2, 16: 16}
_READ: Final = {_BASIC_ID: "HBBBHHbbBBBB", _INERTIAL_ID: "hh3x"}


def basic_values(basic: BasicSensors) -> tuple[int, ...]:
    """The fields of ``basic`` in order, as a layout unpacks them."""
    return (basic.timestamp_ms, basic.bumper, basic.wheel_drop, basic.cliff,
            basic.left_encoder, basic.right_encoder, basic.left_pwm, basic.right_pwm,
            basic.buttons, basic.charger, basic.battery_dv, basic.over_current)


@dataclass(frozen=True, slots=True)
class Layout:
    """One learned payload layout.

    marks: reads the chain-defining bytes of a payload; signature: their values here.
    unpack: the basic sensors' values (and the inertial pair if has_inertial).
    """

    length: int
    marks: Callable[[bytes], Any]
    signature: tuple[int, ...]
    unpack: Callable[[bytes], tuple[Any, ...]]
    has_inertial: bool


def _learn(payload: bytes) -> Layout | None:
    """The layout of ``payload`` if it holds the basic sensors (before any inertial block)
    and only sub-payloads of _SIZES (or a valid gyro block), each at most once."""
    i, n = 0, len(payload)
    seen: set[int] = set()
    marks: list[int] = []
    fmt = ["<"]
    while i < n:
        if n - i < 2:
            return None
        sub_id, size = payload[i], payload[i + 1]
        if sub_id in seen or i + 2 + size > n:
            return None
        if sub_id == _GYRO_ID:
            if size < 2 or payload[i + 3] % 3 or size != 2 + 2 * payload[i + 3]:
                return None
            marks.append(i + 3)
        elif _SIZES.get(sub_id) != size:
            return None
        if sub_id == _INERTIAL_ID and _BASIC_ID not in seen:
            return None
        seen.add(sub_id)
        marks += (i, i + 1)
        fmt.append("2x" + _READ.get(sub_id, f"{size}x"))
        i += 2 + size
    if _BASIC_ID not in seen:
        return None
    marks.sort()
    getter = itemgetter(*marks)
    return Layout(n, getter, tuple(getter(payload)), struct.Struct("".join(fmt)).unpack,
                  _INERTIAL_ID in seen)


class LayoutCache:
    """The layouts seen so far, at most ``max_layouts`` (0: never the fast decode); a real
    base uses two or three (the gyro block holds two or three samples). The caller
    serialises access."""

    def __init__(self, max_layouts: int = 16) -> None:
        self._max = max_layouts
        self._count = 0
        self._by_length: dict[int, list[Layout]] = {}

    def find(self, payload: bytes) -> Layout | None:
        """The layout ``payload`` matches (learning it if there is room), or None."""
        candidates = self._by_length.get(len(payload))
        if candidates is not None:
            for layout in candidates:
                if layout.marks(payload) == layout.signature:
                    return layout
        if self._count >= self._max:
            return None
        learned = _learn(payload)
        if learned is not None:
            self._by_length.setdefault(learned.length, []).append(learned)
            self._count += 1
        return learned
