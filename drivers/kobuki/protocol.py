"""Kobuki wire constants: framing, sub-payload ids, bit masks and unit conversions."""

from __future__ import annotations

import math
from collections.abc import Iterator
from enum import IntEnum, IntFlag
from typing import Final

from drivers.errors import FrameError

__all__ = [
    "BATTERY_CRITICAL_V",
    "BATTERY_LOW_V",
    "FEEDBACK_PERIOD_S",
    "FIRMWARE_WHEEL_BASE_M",
    "GYRO_DPS_PER_DIGIT",
    "HEADER",
    "MAX_PAYLOAD_LEN",
    "MAX_WHEEL_SPEED_MPS",
    "METRES_PER_TICK",
    "MIN_PAYLOAD_LEN",
    "TICKS_PER_METRE",
    "Bumper",
    "Buttons",
    "Charger",
    "Cliff",
    "CommandId",
    "ExtraFlag",
    "FeedbackId",
    "KobukiFrameError",
    "OverCurrent",
    "SoundSequence",
    "WheelDrop",
    "checksum",
    "frame",
    "iter_subpayloads",
]

HEADER: Final = b"\xaa\x55"
MAX_PAYLOAD_LEN: Final = 255
# The spec's smallest payload: one sub-payload with one data byte.
MIN_PAYLOAD_LEN: Final = 3

FEEDBACK_PERIOD_S: Final = 0.02
# The geometry the firmware decodes (speed, radius) with; hard-coded in its velocity loop.
FIRMWARE_WHEEL_BASE_M: Final = 0.230
WHEEL_RADIUS_M: Final = 0.035
MAX_WHEEL_SPEED_MPS: Final = 0.7
# 52 ticks per motor revolution through a 6545/132 gearbox.
RAD_PER_TICK: Final = 2.0 * math.pi / (52.0 * 6545.0 / 132.0)
METRES_PER_TICK: Final = RAD_PER_TICK * WHEEL_RADIUS_M
TICKS_PER_METRE: Final = 1.0 / METRES_PER_TICK
GYRO_DPS_PER_DIGIT: Final = 0.00875
CDEG_TO_RAD: Final = math.pi / 18000.0
BATTERY_LOW_V: Final = 14.0
BATTERY_CRITICAL_V: Final = 13.2
BATTERY_DV_PER_V: Final = 10.0
CURRENT_A_PER_UNIT: Final = 0.01


class KobukiFrameError(FrameError):
    """Bytes that do not form a valid Kobuki packet or sub-payload."""


class CommandId(IntEnum):
    """Sub-payload ids of host-to-robot packets."""

    BASE_CONTROL = 1
    SOUND = 3
    SOUND_SEQUENCE = 4
    REQUEST_EXTRA = 9
    CHANGE_FRAME = 10
    REQUEST_EEPROM = 11
    GP_OUTPUT = 12
    SET_CONTROLLER_GAIN = 13
    GET_CONTROLLER_GAIN = 14


class FeedbackId(IntEnum):
    """Sub-payload ids of robot-to-host packets."""

    BASIC_SENSORS = 1
    DOCKING_IR = 3
    INERTIAL = 4
    CLIFF = 5
    CURRENT = 6
    HARDWARE_VERSION = 10
    FIRMWARE_VERSION = 11
    RAW_GYRO = 13
    GP_INPUT = 16
    UDID = 19
    CONTROLLER_INFO = 21


class ExtraFlag(IntFlag):
    """Bits of the request-extra command."""

    HARDWARE_VERSION = 0x01
    FIRMWARE_VERSION = 0x02
    UDID = 0x08


class SoundSequence(IntEnum):
    """Built-in sound sequences."""

    ON = 0
    OFF = 1
    RECHARGE = 2
    BUTTON = 3
    ERROR = 4
    CLEANING_START = 5
    CLEANING_END = 6


class Bumper(IntFlag):
    RIGHT = 0x01
    CENTRE = 0x02
    LEFT = 0x04


class Cliff(IntFlag):
    RIGHT = 0x01
    CENTRE = 0x02
    LEFT = 0x04


class WheelDrop(IntFlag):
    RIGHT = 0x01
    LEFT = 0x02


class Buttons(IntFlag):
    B0 = 0x01
    B1 = 0x02
    B2 = 0x04


class OverCurrent(IntFlag):
    LEFT = 0x01
    RIGHT = 0x02


class Charger(IntEnum):
    """Charger byte values: low nibble is the state, 0x10 means adapter rather than dock."""

    DISCHARGING = 0
    DOCK_CHARGED = 2
    DOCK_CHARGING = 6
    ADAPTER_CHARGED = 18
    ADAPTER_CHARGING = 22


def _fold_steps(n_bytes: int) -> tuple[tuple[int, int], ...]:
    """Shifts and masks that fold an ``n_bytes`` integer in halves down to one byte."""
    width = 1 << max(0, (n_bytes - 1).bit_length())
    steps = []
    while width > 1:
        width //= 2
        steps.append((8 * width, (1 << (8 * width)) - 1))
    return tuple(steps)


# Every packet length has its steps ready; longer data (no packet) folds on the fly.
_FOLDS: Final = {n: _fold_steps(n) for n in range(MAX_PAYLOAD_LEN + 8)}


def checksum(data: bytes | bytearray | memoryview) -> int:
    """XOR of the length byte and every payload byte (the bytes after the header).

    The bytes are read as one integer and folded in halves (about twice as fast as
    XOR-ing them one by one, which drivers.kobuki.bench and the tests compare)."""
    x = int.from_bytes(data, "little")
    n = len(data)
    for shift, mask in _FOLDS[n] if n < len(_FOLDS) else _fold_steps(n):
        x = (x >> shift) ^ (x & mask)
    return x


def frame(payload: bytes) -> bytes:
    """Wrap a payload (one or more sub-payloads) into a complete packet."""
    if not MIN_PAYLOAD_LEN <= len(payload) <= MAX_PAYLOAD_LEN:
        raise KobukiFrameError(f"payload of {len(payload)} bytes cannot be framed")
    body = bytes([len(payload)]) + payload
    return HEADER + body + bytes([checksum(body)])


def iter_subpayloads(payload: bytes) -> Iterator[tuple[int, bytes]]:
    """Split a payload into ``(id, data)``; raises KobukiFrameError if the chain is malformed."""
    i = 0
    n = len(payload)
    while i < n:
        if n - i < 2:
            raise KobukiFrameError(f"truncated sub-payload header at byte {i}")
        sub_id, length = payload[i], payload[i + 1]
        if i + 2 + length > n:
            raise KobukiFrameError(f"sub-payload {sub_id} of {length} bytes overruns the payload")
        yield sub_id, payload[i + 2 : i + 2 + length]
        i += 2 + length
