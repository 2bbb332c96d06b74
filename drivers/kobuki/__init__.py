"""The Kobuki base: wire codec, stream parser, driver, and a simulated firmware on a pty."""

from __future__ import annotations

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
