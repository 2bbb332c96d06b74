"""The NatNet messages other than frames and model definitions, as frozen values.

Their decoding and encoding are in ``drivers.natnet.messages``, which also exports these.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import Enum

from drivers.natnet.frame import FrameOfData
from drivers.natnet.models import ModelDefinitions
from drivers.natnet.protocol import NatNetVersion

__all__ = [
    "ConnectForm",
    "ConnectRequest",
    "EchoRequest",
    "EchoResponse",
    "Message",
    "RawMessage",
    "Request",
    "Response",
    "ServerInfo",
    "Version4",
]

Version4 = tuple[int, int, int, int]


@dataclass(frozen=True, slots=True)
class ServerInfo:
    """NAT_SERVERINFO: application, bitstream version and (NatNet >= 3) connection info."""

    name: str
    app_version: Version4
    natnet_version: Version4
    high_res_clock_hz: int | None = None
    data_port: int | None = None
    is_multicast: bool | None = None
    multicast_group: str | None = None

    @property
    def version(self) -> NatNetVersion:
        """The bitstream version the server sends."""
        return NatNetVersion.of(self.natnet_version)


class ConnectForm(Enum):
    """The five NAT_CONNECT payload shapes seen in the field (deploy/MOTIVE.md, section 10)."""

    EMPTY = "empty"  # PacketClient <= 3.1: no payload
    PING = "ping"  # Python samples <= 4.0: "Ping\0"
    SENDER = "sender"  # NatNetLib 3.0: sSender (264 bytes)
    SENDER_OPTIONS = "sender_options"  # PacketClient 4.x: sSender + options + 4 spare (273)
    PYTHON = "python"  # Python sample 4.1+: "Ping" in a 270-byte sSender + options, then NUL


@dataclass(frozen=True, slots=True)
class ConnectRequest:
    """NAT_CONNECT (and NAT_DISCOVERY, which carries the same sSender)."""

    form: ConnectForm = ConnectForm.SENDER_OPTIONS
    name: str = ""
    app_version: Version4 = (0, 0, 0, 0)
    natnet_version: Version4 = (0, 0, 0, 0)
    subscribed_data_only: bool = False
    requested_version: Version4 = (0, 0, 0, 0)  # all zero: the server's current version


@dataclass(frozen=True, slots=True)
class Request:
    """NAT_REQUEST: an ASCII command string such as "FrameRate"."""

    command: str


@dataclass(frozen=True, slots=True)
class Response:
    """NAT_RESPONSE: 4 bytes (int32 or float32, by command) or a NUL-terminated string."""

    payload: bytes

    def as_int32(self) -> int | None:
        """The payload as an int32, if it is 4 bytes."""
        return struct.unpack("<i", self.payload)[0] if len(self.payload) == 4 else None

    def as_float32(self) -> float | None:
        """The payload as a float32, if it is 4 bytes."""
        return struct.unpack("<f", self.payload)[0] if len(self.payload) == 4 else None

    def as_text(self) -> str:
        """The payload up to its first NUL, as text."""
        return self.payload.split(b"\0", 1)[0].decode("utf-8", errors="replace")


@dataclass(frozen=True, slots=True)
class EchoRequest:
    """NAT_ECHOREQUEST: the client's timestamp."""

    client_timestamp: int


@dataclass(frozen=True, slots=True)
class EchoResponse:
    """NAT_ECHORESPONSE: the echoed client timestamp and the server's ticks at receipt."""

    client_timestamp: int
    server_ticks: int


@dataclass(frozen=True, slots=True)
class RawMessage:
    """A message passed through undecoded: keep-alive, disconnect, message strings, id 100."""

    message_id: int
    payload: bytes = b""


Message = (
    ServerInfo
    | ConnectRequest
    | Request
    | Response
    | EchoRequest
    | EchoResponse
    | RawMessage
    | FrameOfData
    | ModelDefinitions
)
