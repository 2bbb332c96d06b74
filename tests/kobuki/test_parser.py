"""The stream parser on hand-made streams: partial reads, garbage, false headers, resync."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.kobuki.commands import BaseControl, encode_packet
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import frame


@pytest.fixture(scope="module")
def packets(vectors_dir: Path) -> list[bytes]:
    return [(vectors_dir / f"tortuga_feedback_{i}.bin").read_bytes() for i in (1, 2, 3)]


def payload(packet: bytes) -> bytes:
    return packet[3:-1]


def test_garbage_before_between_and_after(packets: list[bytes]) -> None:
    parser = PacketParser()
    stream = b"\x01\x02\xaa\x00" + packets[0] + b"\xff\xaa" + packets[1] + b"\x10\x55\xaa"
    assert parser.feed(stream) == [payload(packets[0]), payload(packets[1])]
    stats = parser.stats()
    assert stats.packets == 2 and stats.garbage_bytes == 8 and stats.dropped == 0


def test_split_anywhere(packets: list[bytes]) -> None:
    stream = packets[0] + packets[1]
    for cut in range(1, len(stream)):
        parser = PacketParser()
        got = parser.feed(stream[:cut]) + parser.feed(stream[cut:])
        assert got == [payload(packets[0]), payload(packets[1])], cut


def test_aa_aa_55_header(packets: list[bytes]) -> None:
    assert PacketParser().feed(b"\xaa" + packets[0]) == [payload(packets[0])]


def test_truncated_packet_then_real_packet_is_not_lost(packets: list[bytes]) -> None:
    """The official finder's overshoot failure: a partial packet swallows the next one."""
    parser = PacketParser()
    got = parser.feed(packets[0][:30] + packets[1] + packets[2])
    assert got == [payload(packets[1]), payload(packets[2])]
    assert parser.stats().dropped >= 1


def test_bad_checksum_resyncs_at_header_plus_one(packets: list[bytes]) -> None:
    bad = packets[0][:-1] + bytes([packets[0][-1] ^ 1])
    parser = PacketParser()
    assert parser.feed(bad + packets[1]) == [payload(packets[1])]
    assert parser.stats().bad_checksum == 1


def test_false_header_with_large_length_does_not_swallow(packets: list[bytes]) -> None:
    parser = PacketParser()
    got = parser.feed(b"\xaa\x55\xf0\x01\x0f" + packets[0])
    assert got == [payload(packets[0])], "a real packet inside a pending false candidate is emitted"
    assert parser.feed(packets[1]) == [payload(packets[1])]


def test_checksum_valid_false_packet_loses_to_the_real_packet_inside(packets: list[bytes]) -> None:
    """A false header whose span ends inside a real packet and whose checksum and chain pass."""
    real, r = packets[0], 40
    length = 2 + 3 + r
    false = bytearray([0xAA, 0x55, length, 0x07, length - 2, 0x11, 0x22, 0x00])
    xor = 0
    for b in false[2:] + real[: r + 1]:  # the real byte at r lands on the false checksum
        xor ^= b
    false[-1] = xor
    parser = PacketParser()
    assert parser.feed(bytes(false) + real + packets[1]) == [payload(real), payload(packets[1])]
    assert parser.stats().swallowing == 1


def test_aa55_inside_a_payload_is_not_a_header() -> None:
    inner = encode_packet(BaseControl(0x55AA, 0x55AA - 0x10000 if 0x55AA > 32767 else 0x55AA))
    assert b"\xaa\x55" in inner[3:]
    parser = PacketParser()
    assert parser.feed(inner + inner) == [inner[3:-1]], "no waiting behind an implausible AA 55"
    # The second one ends in 'AA 55 03': what follows decides whether that is a header.
    assert parser.feed(b"\x00\x00") == [inner[3:-1]]
    assert parser.stats().dropped == 0


def test_length_below_minimum_and_bad_chain_are_dropped() -> None:
    parser = PacketParser()
    empty = b"\xaa\x55\x00\x00"
    broken_chain = b"\xaa\x55\x03\x01\x05\x00" + bytes([0x03 ^ 0x01 ^ 0x05])
    good = frame(bytes([1, 1, 9]))
    assert parser.feed(empty + broken_chain + good) == [bytes([1, 1, 9])]
    assert parser.stats().malformed == 2


def test_buffer_stays_bounded_on_endless_garbage() -> None:
    parser = PacketParser()
    for _ in range(100):
        parser.feed(bytes(range(256)) * 20)
    assert len(parser._buf) < 300  # noqa: SLF001 - bounded internal state is the point
