"""The simulated Motive's answers to NAT_REQUEST command strings."""

from __future__ import annotations

from typing import Final

from drivers.natnet.messages import encode_packet, encode_response
from drivers.natnet.protocol import SUPPORTED_VERSIONS, MessageId, NatNetVersion

__all__ = ["answer_request"]

_CONSTANT_REPLIES: Final[dict[str, int | float]] = {
    "UnitsToMillimeters": 1000.0, "CurrentMode": 0, "AnalogSamplesPerMocapFrame": 0,
    "TimelinePlay": 0, "TimelineStop": 0, "LiveMode": 0, "SubscribedDataOnly": 0,
}  # fmt: skip
_ACCEPTED_PREFIXES: Final = ("SetPlaybackCurrentFrame,", "SubscribeToData,", "SubscribeByID,")


def answer_request(
    command: str, *, rate_hz: float, version: NatNetVersion, may_switch: bool
) -> tuple[bytes, NatNetVersion | None]:
    """The reply packet to ``command``, and the bitstream version to switch to (or None).

    "Bitstream,X.Y" switches to a supported version only when ``may_switch`` (unicast).
    """
    if command == "FrameRate":
        return encode_response(float(rate_hz)), None
    if command == "Bitstream":
        return encode_response(f"Bitstream,{version}"), None
    if command.startswith("Bitstream,"):
        try:
            wanted: NatNetVersion | None = NatNetVersion.parse(command.split(",", 1)[1])
        except ValueError:
            wanted = None
        if wanted in SUPPORTED_VERSIONS and may_switch:
            return encode_response(0), wanted
        return encode_response(1), None
    if command in _CONSTANT_REPLIES:
        return encode_response(_CONSTANT_REPLIES[command]), None
    if command.startswith(_ACCEPTED_PREFIXES):
        return encode_response(0), None
    return encode_packet(MessageId.UNRECOGNIZED_REQUEST, command.encode()[:255] + b"\0"), None
