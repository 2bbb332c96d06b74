"""OptiTrack NatNet 2.5 to 4.2: codec and client (the simulated Motive server: ``.sim``)."""

from __future__ import annotations

from drivers.natnet.frame import FrameOfData, LabeledMarker, RigidBody
from drivers.natnet.messages import ServerInfo, decode_packet
from drivers.natnet.models import ModelDefinitions, RigidBodyDescription
from drivers.natnet.protocol import MessageId, NatNetDecodeError, NatNetVersion

__all__ = [
    "FrameOfData",
    "LabeledMarker",
    "MessageId",
    "ModelDefinitions",
    "NatNetDecodeError",
    "NatNetVersion",
    "RigidBody",
    "RigidBodyDescription",
    "ServerInfo",
    "decode_packet",
]
