"""Command sub-payloads: the canonical bytes of the protocol rules
(deploy/KOBUKI.md, section 5), byte for byte."""

from __future__ import annotations

import random

import pytest

from drivers.kobuki.commands import (
    BaseControl,
    Command,
    GetControllerGain,
    GpOutput,
    RequestExtra,
    SetControllerGain,
    Sound,
    SoundSequenceCommand,
    UnknownCommand,
    decode_commands,
    encode_command,
    encode_packet,
    sound_note,
)
from drivers.kobuki.convert import speed_radius_from_velocity
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import ExtraFlag, KobukiFrameError, SoundSequence, frame

VELOCITY_CASES = [
    ("stop", 0.0, 0.0, "AA 55 06 01 04 00 00 00 00 03"),
    ("forward", 0.1, 0.0, "AA 55 06 01 04 64 00 00 00 67"),
    ("reverse", -0.2, 0.0, "AA 55 06 01 04 38 FF 00 00 C4"),
    ("spin_ccw", 0.0, 1.0, "AA 55 06 01 04 73 00 01 00 71"),
    ("spin_cw", 0.0, -0.5, "AA 55 06 01 04 C7 FF 01 00 3A"),
    ("arc_left", 0.2, 0.5, "AA 55 06 01 04 01 01 90 01 92"),
    ("arc_right", 0.2, -0.5, "AA 55 06 01 04 01 01 70 FE 8D"),
    ("arc_reverse", -0.2, 0.5, "AA 55 06 01 04 FF FE 70 FE 8C"),
]

COMMAND_CASES: list[tuple[str, Command, str]] = [
    ("request_versions", RequestExtra(ExtraFlag(0x0B)), "AA 55 04 09 02 0B 00 04"),
    ("get_gain", GetControllerGain(), "AA 55 03 0E 01 00 0C"),
    ("set_gain", SetControllerGain(1, 100000, 100, 2000),
     "AA 55 0F 0D 0D 01 A0 86 01 00 64 00 00 00 D0 07 00 00 9A"),
    ("sound_on", SoundSequenceCommand(SoundSequence.ON), "AA 55 03 04 01 00 06"),
    ("sound_440", Sound(sound_note(440.0), 100), "AA 55 05 03 03 3A 03 64 58"),
    ("gp_rails", GpOutput(0x00F0), "AA 55 04 0C 02 F0 00 FA"),
    ("gp_led1_green", GpOutput(0x02F0), "AA 55 04 0C 02 F0 02 F8"),
]


@pytest.mark.parametrize(("v", "omega", "expected"), [c[1:] for c in VELOCITY_CASES],
                         ids=[c[0] for c in VELOCITY_CASES])
def test_base_control_bytes(v: float, omega: float, expected: str) -> None:
    packet = encode_packet(BaseControl(*speed_radius_from_velocity(v, omega)))
    assert packet == bytes.fromhex(expected)


@pytest.mark.parametrize(("cmd", "expected"), [c[1:] for c in COMMAND_CASES],
                         ids=[c[0] for c in COMMAND_CASES])
def test_command_bytes(cmd: Command, expected: str) -> None:
    assert encode_packet(cmd) == bytes.fromhex(expected)


@pytest.mark.parametrize("case", [*VELOCITY_CASES, *COMMAND_CASES], ids=lambda c: c[0])
def test_canonical_bytes_decode_back(case: tuple[object, ...]) -> None:
    payloads = PacketParser().feed(bytes.fromhex(str(case[-1])))
    assert len(payloads) == 1
    (cmd,) = decode_commands(payloads[0])
    if isinstance(case[1], float):
        assert isinstance(cmd, BaseControl)
    else:
        assert cmd == case[1]


def test_several_commands_in_one_packet_round_trip() -> None:
    cmds: list[Command] = [BaseControl(100, 0), GpOutput(0x00F0), GetControllerGain()]
    payload = PacketParser().feed(encode_packet(*cmds))[0]
    assert decode_commands(payload) == cmds


def test_unknown_and_mis_sized_commands_are_skipped_by_length() -> None:
    payload = bytes([2, 3, 9, 9, 9]) + bytes([1, 2, 5, 5]) + encode_command(BaseControl(7, 0))
    assert decode_commands(payload) == [
        UnknownCommand(2, b"\x09\x09\x09"), UnknownCommand(1, b"\x05\x05"), BaseControl(7, 0)
    ]


def test_malformed_chain_raises_frame_error() -> None:
    with pytest.raises(KobukiFrameError):
        decode_commands(bytes([1, 4, 0, 0]))


def test_out_of_range_values_raise_frame_error() -> None:
    with pytest.raises(KobukiFrameError):
        encode_command(BaseControl(40000, 0))
    with pytest.raises(KobukiFrameError):
        frame(b"")


def test_random_base_control_round_trip() -> None:
    rng = random.Random(3)
    for _ in range(2000):
        cmd = BaseControl(rng.randint(-32768, 32767), rng.randint(-32768, 32767))
        (payload,) = PacketParser().feed(encode_packet(cmd))
        assert decode_commands(payload) == [cmd]


def test_sound_note() -> None:
    assert sound_note(440.0) == 826
    with pytest.raises(ValueError, match="frequency"):
        sound_note(0.0)
