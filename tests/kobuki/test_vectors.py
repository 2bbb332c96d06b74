"""Every real packet in the vectors decodes to decoded_reference.json."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from drivers.kobuki.feedback import FeedbackPacket, decode_feedback
from drivers.kobuki.parser import PacketParser
from tests.kobuki.conftest import VECTORS


def as_reference(packet: FeedbackPacket) -> dict[str, Any]:
    b, i, c, m, g, p = (packet.basic, packet.inertial, packet.cliff_adc, packet.current,
                        packet.gyro, packet.gp_input)
    assert b and i and c and m and g and p
    return {
        "timestamp_ms": b.timestamp_ms, "bumper": b.bumper, "wheel_drop": b.wheel_drop,
        "cliff": b.cliff, "left_encoder": b.left_encoder, "right_encoder": b.right_encoder,
        "left_pwm": b.left_pwm, "right_pwm": b.right_pwm, "buttons": b.buttons,
        "charger": b.charger, "battery_v": b.battery_dv / 10.0, "over_current": b.over_current,
        "angle_cdeg": i.angle_cdeg, "angle_rate_cdeg_s": i.angle_rate_cdeg_s,
        "cliff_adc": [c.right, c.centre, c.left], "current": [m.left, m.right],
        "gyro_frame": g.frame_id, "gyro_n": len(g.samples),
        "digital_in": p.digital_in, "analog_in": list(p.analog_in),
    }


@pytest.mark.parametrize("name", sorted(p.name for p in VECTORS.glob("*.bin")))
def test_vector_decodes_to_reference(
    name: str, vectors_dir: Path, reference: dict[str, list[dict[str, Any]]]
) -> None:
    parser = PacketParser()
    payloads = parser.feed((vectors_dir / name).read_bytes())
    decoded = [as_reference(decode_feedback(p)) for p in payloads]
    assert decoded == reference[name]
    stats = parser.stats()
    assert (stats.garbage_bytes, stats.dropped) == (0, 0)


def test_reference_covers_every_vector(reference: dict[str, Any], vectors_dir: Path) -> None:
    assert set(reference) == {p.name for p in vectors_dir.glob("*.bin")}


@pytest.mark.parametrize("name", sorted(p.name for p in VECTORS.glob("*.bin")))
def test_vector_byte_by_byte(name: str, vectors_dir: Path,
                             reference: dict[str, list[dict[str, Any]]]) -> None:
    parser = PacketParser()
    payloads = [p for byte in (vectors_dir / name).read_bytes() for p in parser.feed(bytes([byte]))]
    assert [as_reference(decode_feedback(p)) for p in payloads] == reference[name]


def test_vectors_sub_payload_order(vectors_dir: Path) -> None:
    payload = PacketParser().feed((vectors_dir / "tortuga_feedback_1.bin").read_bytes())[0]
    ids, i = [], 0
    while i < len(payload):
        ids.append(payload[i])
        i += 2 + payload[i + 1]
    assert ids == [1, 3, 4, 5, 6, 13, 16]
