"""Robot-to-host feedback sub-payloads: decoding and encoding (no I/O).

The values are in ``drivers.kobuki.feedback_types`` and exported from here as well, in
device units (ticks, 0.01 deg, 0.1 V, 10 mA); the driver converts.
"""

from __future__ import annotations

import struct

from drivers.kobuki.feedback_types import (
    BasicSensors,
    CliffAdc,
    ControllerInfo,
    DockingIr,
    FeedbackPacket,
    GpInput,
    Inertial,
    MotorCurrent,
    RawGyro,
    Udid,
    Version,
)
from drivers.kobuki.protocol import FeedbackId, KobukiFrameError, iter_subpayloads

__all__ = [
    "BasicSensors",
    "CliffAdc",
    "ControllerInfo",
    "DockingIr",
    "FeedbackPacket",
    "GpInput",
    "Inertial",
    "MotorCurrent",
    "RawGyro",
    "Udid",
    "Version",
    "decode_feedback",
    "encode_feedback",
]


_BASIC = struct.Struct("<HBBBHHbbBBBB")
_DOCK = struct.Struct("<BBB")
_INERTIAL = struct.Struct("<hh3x")
_CLIFF = struct.Struct("<HHH")
_CURRENT = struct.Struct("<BB")
_VERSION = struct.Struct("<BBBx")
_U16 = struct.Struct("<H")
_GPI = struct.Struct("<H4HHHH")
_UDID = struct.Struct("<III")
_GAIN = struct.Struct("<BIII")
_GYRO_SAMPLE = struct.Struct("<hhh")
# The spare word after the analog inputs reads about 4080 in every capture.
_GPI_SPARE = 4080

_FIELD_OF: dict[int, str] = {
    FeedbackId.BASIC_SENSORS: "basic",
    FeedbackId.DOCKING_IR: "docking_ir",
    FeedbackId.INERTIAL: "inertial",
    FeedbackId.CLIFF: "cliff_adc",
    FeedbackId.CURRENT: "current",
    FeedbackId.HARDWARE_VERSION: "hardware_version",
    FeedbackId.FIRMWARE_VERSION: "firmware_version",
    FeedbackId.RAW_GYRO: "gyro",
    FeedbackId.GP_INPUT: "gp_input",
    FeedbackId.UDID: "udid",
    FeedbackId.CONTROLLER_INFO: "controller_info",
}


def _legacy_version(raw: int) -> Version:
    """Old 2-byte versions: 10100 style (major*10000+minor*100+patch) or 104 style; 123 is 1.0.0."""
    if raw >= 10000:
        return Version(raw // 10000, (raw // 100) % 100, raw % 100, raw)
    if raw == 123:
        return Version(1, 0, 0, raw)
    return Version(raw // 100, (raw // 10) % 10, raw % 10, raw)


def _decode_version(data: bytes) -> Version:
    if len(data) == 2:
        return _legacy_version(_U16.unpack(data)[0])
    patch, minor, major = _VERSION.unpack(data)
    return Version(major, minor, patch)


def _decode_gyro(data: bytes) -> RawGyro:
    frame_id, words = data[0], data[1]
    samples = tuple(s for s in _GYRO_SAMPLE.iter_unpack(data[2 : 2 + 2 * words]))
    return RawGyro(frame_id, samples)


def _gyro_length_ok(data: bytes) -> bool:
    return len(data) >= 2 and data[1] % 3 == 0 and len(data) == 2 + 2 * data[1]


def _decode_sub(sub_id: int, data: bytes) -> object | None:
    """The value of one sub-payload, or None if its length is wrong for its id."""
    n = len(data)
    if sub_id == FeedbackId.BASIC_SENSORS and n == _BASIC.size:
        return BasicSensors(*_BASIC.unpack(data))
    if sub_id == FeedbackId.DOCKING_IR and n == _DOCK.size:
        return DockingIr(*_DOCK.unpack(data))
    if sub_id == FeedbackId.INERTIAL and n == _INERTIAL.size:
        return Inertial(*_INERTIAL.unpack(data))
    if sub_id == FeedbackId.CLIFF and n == _CLIFF.size:
        return CliffAdc(*_CLIFF.unpack(data))
    if sub_id == FeedbackId.CURRENT and n == _CURRENT.size:
        return MotorCurrent(*_CURRENT.unpack(data))
    if sub_id in (FeedbackId.HARDWARE_VERSION, FeedbackId.FIRMWARE_VERSION) and n in (2, 4):
        return _decode_version(data)
    if sub_id == FeedbackId.RAW_GYRO and _gyro_length_ok(data):
        return _decode_gyro(data)
    if sub_id == FeedbackId.GP_INPUT and n == _GPI.size:
        digital, a0, a1, a2, a3, _s0, _s1, _s2 = _GPI.unpack(data)
        return GpInput(digital, (a0, a1, a2, a3))
    if sub_id == FeedbackId.UDID and n == _UDID.size:
        return Udid(*_UDID.unpack(data))
    if sub_id == FeedbackId.CONTROLLER_INFO and n == _GAIN.size:
        return ControllerInfo(*_GAIN.unpack(data))
    return None


def decode_feedback(payload: bytes) -> FeedbackPacket:
    """Decode a packet payload; unknown and mis-sized sub-payloads are skipped and listed.

    Raises KobukiFrameError only when the sub-payload chain itself is malformed.
    """
    values: dict[str, object] = {}
    unknown: list[int] = []
    bad_length: list[int] = []
    for sub_id, data in iter_subpayloads(payload):
        name = _FIELD_OF.get(sub_id)
        if name is None:
            unknown.append(sub_id)
            continue
        value = _decode_sub(sub_id, data)
        if value is None:
            bad_length.append(sub_id)
        else:
            values[name] = value
    return FeedbackPacket(
        **values,  # type: ignore[arg-type]
        unknown_ids=tuple(unknown),
        bad_length_ids=tuple(bad_length),
    )


def _sub(sub_id: FeedbackId, data: bytes) -> bytes:
    return bytes([sub_id, len(data)]) + data


def _encode_version(sub_id: FeedbackId, v: Version) -> bytes:
    if v.legacy_raw is not None:
        return _sub(sub_id, _U16.pack(v.legacy_raw))
    return _sub(sub_id, _VERSION.pack(v.patch, v.minor, v.major))


def encode_feedback(packet: FeedbackPacket) -> bytes:
    """The payload of a feedback packet, sub-payloads in the real firmware's order."""
    out: list[bytes] = []
    try:
        if packet.basic is not None:
            b = packet.basic
            fields = (b.timestamp_ms, b.bumper, b.wheel_drop, b.cliff, b.left_encoder)
            rest = (b.right_encoder, b.left_pwm, b.right_pwm, b.buttons, b.charger)
            data = _BASIC.pack(*fields, *rest, b.battery_dv, b.over_current)
            out.append(_sub(FeedbackId.BASIC_SENSORS, data))
        if packet.docking_ir is not None:
            d = packet.docking_ir
            out.append(_sub(FeedbackId.DOCKING_IR, _DOCK.pack(d.right, d.centre, d.left)))
        if packet.inertial is not None:
            i = packet.inertial
            out.append(_sub(FeedbackId.INERTIAL, _INERTIAL.pack(i.angle_cdeg, i.angle_rate_cdeg_s)))
        if packet.cliff_adc is not None:
            c = packet.cliff_adc
            out.append(_sub(FeedbackId.CLIFF, _CLIFF.pack(c.right, c.centre, c.left)))
        if packet.current is not None:
            m = packet.current
            out.append(_sub(FeedbackId.CURRENT, _CURRENT.pack(m.left, m.right)))
        if packet.hardware_version is not None:
            out.append(_encode_version(FeedbackId.HARDWARE_VERSION, packet.hardware_version))
        if packet.firmware_version is not None:
            out.append(_encode_version(FeedbackId.FIRMWARE_VERSION, packet.firmware_version))
        if packet.udid is not None:
            u = packet.udid
            out.append(_sub(FeedbackId.UDID, _UDID.pack(u.udid0, u.udid1, u.udid2)))
        if packet.gyro is not None:
            g = packet.gyro
            words = b"".join(_GYRO_SAMPLE.pack(*s) for s in g.samples)
            head = bytes([g.frame_id & 0xFF, 3 * len(g.samples)])
            out.append(_sub(FeedbackId.RAW_GYRO, head + words))
        if packet.gp_input is not None:
            p = packet.gp_input
            data = _GPI.pack(p.digital_in, *p.analog_in, _GPI_SPARE, 0, 0)
            out.append(_sub(FeedbackId.GP_INPUT, data))
        if packet.controller_info is not None:
            k = packet.controller_info
            out.append(_sub(FeedbackId.CONTROLLER_INFO, _GAIN.pack(k.gain_type, k.kp, k.ki, k.kd)))
    except struct.error as exc:
        raise KobukiFrameError(f"cannot encode feedback: {exc}") from exc
    return b"".join(out)
