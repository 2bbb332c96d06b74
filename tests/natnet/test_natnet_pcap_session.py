"""The real Motive session captured in a pcap: every packet, in order, decodes as recorded."""

from __future__ import annotations

import socket
import struct
from typing import Any

import pytest

from drivers.natnet.frame import FrameOfData
from drivers.natnet.messages import ServerInfo, decode_packet
from drivers.natnet.protocol import MessageId, NatNetVersion
from tests.natnet.conftest import VECTORS


def udp_payloads_of_pcapng(data: bytes) -> list[tuple[str, str, bytes]]:
    """(source, destination, UDP payload) of every Ethernet/IPv4/UDP packet in a pcapng file."""
    out = []
    pos = 0
    while pos + 8 <= len(data):
        block_type, block_len = struct.unpack_from("<II", data, pos)
        if block_type == 6:  # enhanced packet block
            captured = struct.unpack_from("<I", data, pos + 20)[0]
            frame = data[pos + 28 : pos + 28 + captured]
            if struct.unpack_from("!H", frame, 12)[0] == 0x0800 and frame[23] == 17:
                ihl = (frame[14] & 0x0F) * 4
                udp = 14 + ihl
                src_port, dst_port, length = struct.unpack_from("!HHH", frame, udp)
                src = f"{socket.inet_ntoa(frame[26:30])}:{src_port}"
                dst = f"{socket.inet_ntoa(frame[30:34])}:{dst_port}"
                out.append((src, dst, frame[udp + 8 : udp + length]))
        pos += block_len
    return out


def exposure_to_transmit_ticks(frame: FrameOfData) -> int:
    """Mid-exposure to transmission, in the server's clock ticks (NatNet 3 and later)."""
    assert frame.transmit_ticks is not None and frame.mid_exposure_ticks is not None
    return frame.transmit_ticks - frame.mid_exposure_ticks


def test_the_whole_pcap_session(reference: dict[str, Any]) -> None:
    expected = reference["python_natnet_v3/traffic.pcapng"]
    packets = udp_payloads_of_pcapng((VECTORS / "python_natnet_v3/traffic.pcapng").read_bytes())
    assert len(packets) == 550
    v3 = NatNetVersion(3, 0)
    decoded = [decode_packet(p, v3) for _, _, p in packets if p[0] == MessageId.FRAME_OF_DATA]
    others = [(s, d, p) for s, d, p in packets if p[0] != MessageId.FRAME_OF_DATA]
    assert all(isinstance(f, FrameOfData) for f in decoded)
    frames = [f for f in decoded if isinstance(f, FrameOfData)]
    numbers = [f.frame_number for f in frames]
    assert (len(frames), numbers[0], numbers[-1]) == (
        expected["frame_count"],
        expected["first_frame"],
        expected["last_frame"],
    )
    assert numbers == list(range(numbers[0], numbers[-1] + 1))
    assert {len(p) for _, _, p in packets if p[0] == MessageId.FRAME_OF_DATA} == {
        expected["frame_packet_bytes"]
    }
    stamps = [f.timestamp_s or 0.0 for f in frames]
    steps = [later - earlier for earlier, later in zip(stamps, stamps[1:], strict=False)]
    assert max(abs(step - expected["timestamp_step_s"]) for step in steps) < 1e-6
    assert {b.id for f in frames for b in f.rigid_bodies} == set(expected["rigid_body_ids"])
    assert all(b.tracking_valid for f in frames for b in f.rigid_bodies)
    info = next(decode_packet(p, v3) for _, _, p in others if p[0] == MessageId.SERVER_INFO)
    assert isinstance(info, ServerInfo) and info.high_res_clock_hz
    latencies_ms = sorted(
        1000.0 * exposure_to_transmit_ticks(f) / info.high_res_clock_hz for f in frames
    )
    stats = expected["mid_exposure_to_transmit_ms"]
    assert latencies_ms[0] == pytest.approx(stats["min"], rel=1e-6)
    assert latencies_ms[-1] == pytest.approx(stats["max"], rel=1e-6)
    assert (VECTORS / "python_natnet_v3/mocapframe_packet_v3.bin").read_bytes() == next(
        p for _, _, p in packets if p[0] == MessageId.FRAME_OF_DATA
    )
    listed = expected["non_frame_messages"]
    assert len(others) == len(listed)
    for (src, dst, payload), item in zip(others, listed, strict=True):
        assert (src, dst, payload[0], struct.unpack_from("<H", payload, 2)[0]) == (
            item["src"],
            item["dst"],
            item["message_id"],
            item["n_data_bytes"],
        )
        decode_packet(payload, v3)  # every message of the session decodes
