"""The Kobuki base: wire codec, stream parser, driver, and a simulated firmware on a pty.

The names below load their module when first used (PEP 562), so a process that needs one
part does not pay for the rest: the simulator's standby pacer, which needs only the
shared slot, started 0.1 s of CPU sooner (of about 0.2 s) without the driver and the
firmware, a start that beside CPU hogs had left its base uncovered.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Final

if TYPE_CHECKING:
    from drivers.kobuki.commands import (
        BaseControl,
        GetControllerGain,
        GpOutput,
        RequestExtra,
        SetControllerGain,
        Sound,
        SoundSequenceCommand,
        decode_commands,
        encode_packet,
    )
    from drivers.kobuki.convert import (
        body_velocity_from_speed_radius,
        speed_radius_from_velocity,
        wheel_speeds_from_speed_radius,
    )
    from drivers.kobuki.driver import KobukiBase
    from drivers.kobuki.events import EventKind, KobukiEvent
    from drivers.kobuki.feedback import FeedbackPacket, decode_feedback, encode_feedback
    from drivers.kobuki.firmware import KobukiFirmware, ReceivedCommand
    from drivers.kobuki.odometry import Odometry
    from drivers.kobuki.parser import PacketParser, ParserStats
    from drivers.kobuki.protocol import KobukiFrameError
    from drivers.kobuki.sensors import SensorState
    from drivers.kobuki.state import KobukiFeedback, KobukiHealth

# name -> the module of this package that defines it
_HOMES: Final = {
    "BaseControl": "commands",
    "EventKind": "events",
    "FeedbackPacket": "feedback",
    "GetControllerGain": "commands",
    "GpOutput": "commands",
    "KobukiBase": "driver",
    "KobukiEvent": "events",
    "KobukiFeedback": "state",
    "KobukiFirmware": "firmware",
    "KobukiFrameError": "protocol",
    "KobukiHealth": "state",
    "Odometry": "odometry",
    "PacketParser": "parser",
    "ParserStats": "parser",
    "ReceivedCommand": "firmware",
    "RequestExtra": "commands",
    "SensorState": "sensors",
    "SetControllerGain": "commands",
    "Sound": "commands",
    "SoundSequenceCommand": "commands",
    "body_velocity_from_speed_radius": "convert",
    "decode_commands": "commands",
    "decode_feedback": "feedback",
    "encode_feedback": "feedback",
    "encode_packet": "commands",
    "speed_radius_from_velocity": "convert",
    "wheel_speeds_from_speed_radius": "convert",
}


def __getattr__(name: str) -> object:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "BaseControl",
    "EventKind",
    "FeedbackPacket",
    "GetControllerGain",
    "GpOutput",
    "KobukiBase",
    "KobukiEvent",
    "KobukiFeedback",
    "KobukiFirmware",
    "KobukiFrameError",
    "KobukiHealth",
    "Odometry",
    "PacketParser",
    "ParserStats",
    "ReceivedCommand",
    "RequestExtra",
    "SensorState",
    "SetControllerGain",
    "Sound",
    "SoundSequenceCommand",
    "body_velocity_from_speed_radius",
    "decode_commands",
    "decode_feedback",
    "encode_feedback",
    "encode_packet",
    "speed_radius_from_velocity",
    "wheel_speeds_from_speed_radius",
]
