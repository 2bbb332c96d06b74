"""Feedback sub-payloads: every id of deploy/KOBUKI.md section 5, legacy forms,
odd lengths."""

from __future__ import annotations

import random
import struct

from drivers.kobuki.feedback import (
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
    decode_feedback,
)
from drivers.kobuki.feedback import encode_feedback as encode
from drivers.kobuki.protocol import FeedbackId
from drivers.kobuki.state import gyro_in_robot_radps


def random_packet(rng: random.Random) -> FeedbackPacket:
    def u8() -> int:
        return rng.randrange(256)

    def u16() -> int:
        return rng.randrange(65536)

    def i16() -> int:
        return rng.randint(-32768, 32767)

    return FeedbackPacket(
        basic=BasicSensors(u16(), u8(), u8(), u8(), u16(), u16(), rng.randint(-128, 127),
                           rng.randint(-128, 127), u8(), u8(), u8(), u8()),
        docking_ir=DockingIr(u8(), u8(), u8()),
        inertial=Inertial(i16(), i16()),
        cliff_adc=CliffAdc(u16(), u16(), u16()),
        current=MotorCurrent(u8(), u8()),
        hardware_version=Version(u8(), u8(), u8()) if rng.random() < 0.3 else None,
        firmware_version=Version(u8(), u8(), u8()) if rng.random() < 0.3 else None,
        udid=Udid(rng.getrandbits(32), rng.getrandbits(32), rng.getrandbits(32))
        if rng.random() < 0.3 else None,
        gyro=RawGyro(u8(), tuple((i16(), i16(), i16()) for _ in range(rng.choice((2, 3))))),
        gp_input=GpInput(u16(), (u16(), u16(), u16(), u16())),
        controller_info=ControllerInfo(u8(), rng.getrandbits(32), rng.getrandbits(32),
                                       rng.getrandbits(32)) if rng.random() < 0.3 else None,
    )


def test_random_round_trip() -> None:
    rng = random.Random(11)
    for _ in range(3000):
        packet = random_packet(rng)
        assert decode_feedback(encode(packet)) == packet


def test_real_feedback_lengths() -> None:
    rng = random.Random(1)
    packet = random_packet(rng)
    n2 = FeedbackPacket(**{**{f: getattr(packet, f) for f in ("basic", "docking_ir", "inertial",
                        "cliff_adc", "current", "gp_input")},
                        "gyro": RawGyro(0, ((0, 0, 0), (0, 0, 0)))})
    assert len(encode(n2)) == 0x4D
    n3 = FeedbackPacket(**{**{f: getattr(n2, f) for f in ("basic", "docking_ir", "inertial",
                        "cliff_adc", "current", "gp_input")},
                        "gyro": RawGyro(0, ((0, 0, 0),) * 3)})
    assert len(encode(n3)) == 0x53


def test_legacy_two_byte_versions() -> None:
    def one(sub_id: int, raw: int) -> Version | None:
        packet = decode_feedback(bytes([sub_id, 2]) + struct.pack("<H", raw))
        return packet.hardware_version if sub_id == 10 else packet.firmware_version

    assert str(one(10, 104)) == "1.0.4"
    assert str(one(11, 123)) == "1.0.0"
    assert str(one(11, 110)) == "1.1.0"
    assert str(one(11, 10100)) == "1.1.0"
    assert str(one(11, 10101)) == "1.1.1"
    assert one(11, 10101) == Version(1, 1, 1, legacy_raw=10101)


def test_version_and_udid_from_the_docs() -> None:
    payload = bytes.fromhex("0A04 04000100 0B04 00020100 130C 30FFD205 4D583632 22612551")
    packet = decode_feedback(payload)
    assert str(packet.hardware_version) == "1.0.4"
    assert str(packet.firmware_version) == "1.2.0"
    assert str(packet.udid) == "97713968-842422349-1361404194"


def test_udid_from_a_qbot2_capture() -> None:
    packet = decode_feedback(bytes.fromhex("130C33FFDA054D5439374163195 1".replace(" ", "")))
    assert str(packet.udid) == "98238259-926504013-1360618305"


def test_unknown_ids_and_wrong_lengths_are_skipped_by_declared_length() -> None:
    good = encode(FeedbackPacket(inertial=Inertial(100, -5)))
    payload = (bytes([15, 17]) + bytes(17)           # EEPROM: defined, not parsed
               + bytes([FeedbackId.BASIC_SENSORS, 4, 1, 2, 3, 4])  # wrong length
               + bytes([FeedbackId.RAW_GYRO, 5, 0, 1, 0, 0, 0])    # 1 word: not 3N
               + good + bytes([200, 0]))
    packet = decode_feedback(payload)
    assert packet.inertial == Inertial(100, -5)
    assert packet.basic is None and packet.gyro is None
    assert packet.unknown_ids == (15, 200)
    assert packet.bad_length_ids == (FeedbackId.BASIC_SENSORS, FeedbackId.RAW_GYRO)


def test_gyro_axes_in_robot_frame() -> None:
    ((x, y, z),) = gyro_in_robot_radps(RawGyro(0, ((1000, 2000, 3000),)))
    scale = 0.00875 * 3.141592653589793 / 180.0
    assert (x, y, z) == (-2000 * scale, 1000 * scale, 3000 * scale)
