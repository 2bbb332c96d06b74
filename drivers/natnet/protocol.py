"""NatNet wire constants: message ids, ports, bitstream versions and the codec's error type."""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import IntEnum, IntFlag
from typing import Final

from drivers.errors import FrameError

__all__ = [
    "DEFAULT_COMMAND_PORT",
    "DEFAULT_DATA_PORT",
    "DEFAULT_MULTICAST_GROUP",
    "FrameParams",
    "MAX_PACKET_BYTES",
    "MessageId",
    "NatNetDecodeError",
    "NatNetVersion",
    "RigidBodyParams",
    "SUPPORTED_VERSIONS",
]


class NatNetDecodeError(FrameError):
    """Bytes that do not form a valid NatNet packet for the given bitstream version."""


class MessageId(IntEnum):
    """The uint16 message id that opens every NatNet datagram."""

    CONNECT = 0
    SERVER_INFO = 1
    REQUEST = 2
    RESPONSE = 3
    REQUEST_MODEL_DEF = 4
    MODEL_DEF = 5
    REQUEST_FRAME_OF_DATA = 6
    FRAME_OF_DATA = 7
    MESSAGE_STRING = 8
    DISCONNECT = 9
    KEEP_ALIVE = 10
    DISCONNECT_BY_TIMEOUT = 11
    ECHO_REQUEST = 12
    ECHO_RESPONSE = 13
    DISCOVERY = 14
    UNRECOGNIZED_REQUEST = 100


class FrameParams(IntFlag):
    """Bits of the frame-level params field (only the first two are reliable: deploy/MOTIVE.md,
    section 10)."""

    RECORDING = 0x01
    MODELS_CHANGED = 0x02
    EDIT_MODE = 0x04
    BITSTREAM_CHANGED = 0x08


class RigidBodyParams(IntFlag):
    """Bits of a rigid body's params field."""

    TRACKING_VALID = 0x01


DEFAULT_COMMAND_PORT: Final = 1510
DEFAULT_DATA_PORT: Final = 1511
DEFAULT_MULTICAST_GROUP: Final = "239.255.42.99"
HEADER_BYTES: Final = 4
MAX_PACKET_BYTES: Final = 65535 + HEADER_BYTES
SENDER_NAME_BYTES: Final = 256

_VERSION_RE: Final = re.compile(r"^\s*(\d{1,3})\.(\d{1,3})(?:\.(\d{1,3}))?(?:\.(\d{1,3}))?\s*$")


@dataclass(frozen=True, slots=True, order=True)
class NatNetVersion:
    """A NatNet bitstream version; only major and minor change the layout."""

    major: int
    minor: int

    def __post_init__(self) -> None:
        if not (0 <= self.major <= 255 and 0 <= self.minor <= 255):
            raise ValueError(f"version parts must be 0..255, got {self.major}.{self.minor}")

    @classmethod
    def parse(cls, text: str) -> NatNetVersion:
        """Parse "X.Y" (extra ".build.revision" parts are ignored)."""
        match = _VERSION_RE.match(text)
        if match is None:
            raise ValueError(f"not a NatNet version (expected X.Y): {text!r}")
        return cls(int(match.group(1)), int(match.group(2)))

    @classmethod
    def of(cls, parts: tuple[int, ...]) -> NatNetVersion:
        """From a 4-byte version array such as ServerInfo's NatNetVersion."""
        return cls(parts[0], parts[1])

    def at_least(self, major: int, minor: int) -> bool:
        """Whether this version is major.minor or newer."""
        return (self.major, self.minor) >= (major, minor)

    @property
    def parts(self) -> tuple[int, int, int, int]:
        """As the 4-byte array of the wire."""
        return (self.major, self.minor, 0, 0)

    def __str__(self) -> str:
        return f"{self.major}.{self.minor}"


SUPPORTED_VERSIONS: Final = tuple(
    NatNetVersion(major, minor)
    for major, minor in (
        (2, 5), (2, 6), (2, 7), (2, 8), (2, 9), (2, 10), (2, 11),
        (3, 0), (3, 1), (4, 0), (4, 1), (4, 2),
    )
)  # fmt: skip
