"""The decode benchmark runs and reports sane figures (speed itself is not asserted)."""

from __future__ import annotations

import json

import pytest

from drivers.kobuki.bench import KobukiDecodeBench, decode_rates, main, plain_decode
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import frame


def test_decode_rates_are_sane() -> None:
    result = decode_rates(0.15)
    assert isinstance(result, KobukiDecodeBench)
    assert result.packet_bytes == 81
    # generous: a loaded 2-core machine does thousands a second, the idle one 10^5
    assert result.driver_pps > 1000 and result.plain_pps > 1000
    assert result.full_decode_pps > 100
    assert result.ratio == pytest.approx(result.plain_pps / result.driver_pps)


def test_the_plain_decoder_checks_the_packet() -> None:
    packet = frame(b"\x01\x0f" + bytes(15))
    assert plain_decode(packet) == {1: (0,) * 12}
    assert PacketParser().feed(packet) == [packet[3:-1]]
    assert plain_decode(packet[:-1] + bytes([packet[-1] ^ 1])) is None


def test_the_command_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--json", "--seconds", "0.05"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"driver_pps", "full_decode_pps", "plain_pps", "ratio", "packet_bytes"}
