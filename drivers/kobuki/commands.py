"""Host-to-robot command sub-payloads: typed values, their encoding and decoding (no I/O)."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from drivers.kobuki.protocol import CommandId, ExtraFlag, KobukiFrameError, frame, iter_subpayloads

__all__ = [
    "BaseControl",
    "Command",
    "GetControllerGain",
    "GpOutput",
    "RequestExtra",
    "SetControllerGain",
    "Sound",
    "SoundSequenceCommand",
    "UnknownCommand",
    "decode_commands",
    "encode_command",
    "encode_packet",
    "sound_note",
]


@dataclass(frozen=True, slots=True)
class BaseControl:
    """speed_mmps: outer-wheel speed; radius_mm: 0 straight, 1 spin in place, else turn radius."""

    speed_mmps: int
    radius_mm: int


@dataclass(frozen=True, slots=True)
class Sound:
    """note: 1 / (f * 2.75 us), see ``sound_note``; duration in ms."""

    note: int
    duration_ms: int


@dataclass(frozen=True, slots=True)
class SoundSequenceCommand:
    sequence: int


@dataclass(frozen=True, slots=True)
class RequestExtra:
    flags: ExtraFlag


@dataclass(frozen=True, slots=True)
class GpOutput:
    """The whole 16-bit output state (digital outs, power rails, LEDs) at once."""

    bits: int


@dataclass(frozen=True, slots=True)
class SetControllerGain:
    """gain_type 0 factory, 1 user; gains are multiplied by 1000 on the wire."""

    gain_type: int
    kp: int
    ki: int
    kd: int


@dataclass(frozen=True, slots=True)
class GetControllerGain:
    pass


@dataclass(frozen=True, slots=True)
class UnknownCommand:
    """A sub-payload with an id this codec does not know, or a known id with a wrong length."""

    sub_id: int
    data: bytes


Command = (
    BaseControl
    | Sound
    | SoundSequenceCommand
    | RequestExtra
    | GpOutput
    | SetControllerGain
    | GetControllerGain
    | UnknownCommand
)

_BASE = struct.Struct("<hh")
_SOUND = struct.Struct("<HB")
_U8 = struct.Struct("<B")
_U16 = struct.Struct("<H")
_GAIN = struct.Struct("<BIII")


def sound_note(frequency_hz: float) -> int:
    """The note value of a tone: round(1 / (f * 0.00000275))."""
    if not frequency_hz > 0.0:
        raise ValueError(f"frequency_hz must be > 0, got {frequency_hz}")
    return round(1.0 / (frequency_hz * 0.00000275))


def _sub(sub_id: CommandId, data: bytes) -> bytes:
    return bytes([sub_id, len(data)]) + data


def encode_command(cmd: Command) -> bytes:
    """One command as a sub-payload ``[id][len][data]``."""
    try:
        match cmd:
            case BaseControl(speed, radius):
                return _sub(CommandId.BASE_CONTROL, _BASE.pack(speed, radius))
            case Sound(note, duration):
                return _sub(CommandId.SOUND, _SOUND.pack(note, duration))
            case SoundSequenceCommand(seq):
                return _sub(CommandId.SOUND_SEQUENCE, _U8.pack(seq))
            case RequestExtra(flags):
                return _sub(CommandId.REQUEST_EXTRA, _U16.pack(int(flags)))
            case GpOutput(bits):
                return _sub(CommandId.GP_OUTPUT, _U16.pack(bits))
            case SetControllerGain(gain_type, kp, ki, kd):
                return _sub(CommandId.SET_CONTROLLER_GAIN, _GAIN.pack(gain_type, kp, ki, kd))
            case GetControllerGain():
                return _sub(CommandId.GET_CONTROLLER_GAIN, b"\x00")
            case UnknownCommand(sub_id, data):
                return bytes([sub_id, len(data)]) + data
    except struct.error as exc:
        raise KobukiFrameError(f"cannot encode {cmd!r}: {exc}") from exc
    raise KobukiFrameError(f"not a command: {cmd!r}")


def encode_packet(*commands: Command) -> bytes:
    """A complete packet carrying the given commands (the official driver sends one each)."""
    return frame(b"".join(encode_command(c) for c in commands))


def _decode_one(sub_id: int, data: bytes) -> Command:
    n = len(data)
    if sub_id == CommandId.BASE_CONTROL and n == _BASE.size:
        return BaseControl(*_BASE.unpack(data))
    if sub_id == CommandId.SOUND and n == _SOUND.size:
        return Sound(*_SOUND.unpack(data))
    if sub_id == CommandId.SOUND_SEQUENCE and n == 1:
        return SoundSequenceCommand(data[0])
    if sub_id == CommandId.REQUEST_EXTRA and n == 2:
        return RequestExtra(ExtraFlag(_U16.unpack(data)[0]))
    if sub_id == CommandId.GP_OUTPUT and n == 2:
        return GpOutput(_U16.unpack(data)[0])
    if sub_id == CommandId.SET_CONTROLLER_GAIN and n == _GAIN.size:
        return SetControllerGain(*_GAIN.unpack(data))
    if sub_id == CommandId.GET_CONTROLLER_GAIN and n == 1:
        return GetControllerGain()
    return UnknownCommand(sub_id, bytes(data))


def decode_commands(payload: bytes) -> list[Command]:
    """Every command in a packet payload, in order; unknown or mis-sized ones as UnknownCommand."""
    return [_decode_one(sub_id, data) for sub_id, data in iter_subpayloads(payload)]
