"""NatNet packets other than frames and model definitions, and the packet-level dispatch.

Every datagram is ``uint16 message id, uint16 nDataBytes, payload``; ``decode_packet``
checks the total length, then decodes the payload by id for the given bitstream version.
The message values are in ``drivers.natnet.message_types`` and exported from here as well.
"""

from __future__ import annotations

import socket
import struct
from typing import Final

from drivers.natnet.frame_codec import read_frame
from drivers.natnet.message_types import (
    ConnectForm,
    ConnectRequest,
    EchoRequest,
    EchoResponse,
    Message,
    RawMessage,
    Request,
    Response,
    ServerInfo,
    Version4,
)
from drivers.natnet.models_codec import read_model_definitions
from drivers.natnet.protocol import (
    HEADER_BYTES,
    SENDER_NAME_BYTES,
    MessageId,
    NatNetDecodeError,
    NatNetVersion,
)
from drivers.natnet.wire import Reader, Writer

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
    "decode_packet",
    "encode_connect",
    "encode_echo_request",
    "encode_echo_response",
    "encode_packet",
    "encode_request",
    "encode_response",
    "encode_server_info",
    "read_connect",
    "read_server_info",
]

_HEADER: Final = struct.Struct("<HH")
SENDER_BYTES: Final = SENDER_NAME_BYTES + 8
CONNECTION_INFO_BYTES: Final = 15
MAX_PAYLOAD_BYTES: Final = 0xFFFF
_KNOWN_IDS: Final = frozenset(int(m) for m in MessageId)


def encode_packet(message_id: int, payload: bytes = b"") -> bytes:
    """Prefix a payload with its header."""
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise ValueError(f"payload of {len(payload)} bytes exceeds nDataBytes' 65535")
    return _HEADER.pack(message_id, len(payload)) + payload


def _version4(r: Reader) -> Version4:
    return tuple(r.raw(4))  # type: ignore[return-value]


def read_server_info(r: Reader) -> ServerInfo:
    """Decode a sSender (2.x) or sSender_Server (3.0+) payload, told apart by its length."""
    if r.remaining not in (SENDER_BYTES, SENDER_BYTES + CONNECTION_INFO_BYTES):
        raise NatNetDecodeError(f"server info of {r.remaining} bytes (expected 264 or 279)")
    name = r.fixed_str(SENDER_NAME_BYTES)
    app, natnet = _version4(r), _version4(r)
    if not r.remaining:
        return ServerInfo(name, app, natnet)
    clock_hz, port = r.u64(), r.u16()
    multicast = r.raw(1)[0] != 0
    group = socket.inet_ntoa(r.raw(4))
    return ServerInfo(name, app, natnet, clock_hz, port, multicast, group)


def encode_server_info(info: ServerInfo) -> bytes:
    """A whole NAT_SERVERINFO packet; the connection info is written when all its fields are set."""
    w = Writer()
    w.fixed_str(info.name, SENDER_NAME_BYTES)
    w.raw(bytes(info.app_version))
    w.raw(bytes(info.natnet_version))
    tail = (info.high_res_clock_hz, info.data_port, info.is_multicast, info.multicast_group)
    if all(field is not None for field in tail):
        w.u64(info.high_res_clock_hz or 0)
        w.u16(info.data_port or 0)
        w.raw(b"\x01" if info.is_multicast else b"\x00")
        w.raw(socket.inet_aton(info.multicast_group or "0.0.0.0"))
    return encode_packet(MessageId.SERVER_INFO, bytes(w.buf))


def read_connect(r: Reader) -> ConnectRequest:
    """Decode NAT_CONNECT or NAT_DISCOVERY in any of its five forms."""
    size = r.remaining
    if size == 0:
        return ConnectRequest(ConnectForm.EMPTY)
    if size < SENDER_BYTES:
        text = r.raw(size).split(b"\0", 1)[0].decode("utf-8", errors="replace")
        return ConnectRequest(ConnectForm.PING, name=text)
    name = r.fixed_str(SENDER_NAME_BYTES)
    app, natnet = _version4(r), _version4(r)
    if not r.remaining:
        return ConnectRequest(ConnectForm.SENDER, name, app, natnet)
    if r.remaining < 5:
        raise NatNetDecodeError(f"connect options of {r.remaining} bytes (expected 5 or more)")
    subscribed = r.raw(1)[0] != 0
    requested = _version4(r)
    form = ConnectForm.PYTHON if size < SENDER_BYTES + 9 else ConnectForm.SENDER_OPTIONS
    r.pos = r.end
    return ConnectRequest(form, name, app, natnet, subscribed, requested)


def encode_connect(request: ConnectRequest, message_id: int = MessageId.CONNECT) -> bytes:
    """A whole NAT_CONNECT (or NAT_DISCOVERY) packet in the request's form."""
    form = request.form
    if form is ConnectForm.EMPTY:
        return encode_packet(message_id)
    if form is ConnectForm.PING:
        return encode_packet(message_id, (request.name or "Ping").encode() + b"\0")
    w = Writer()
    w.fixed_str("Ping" if form is ConnectForm.PYTHON else request.name, SENDER_NAME_BYTES)
    w.raw(bytes(request.app_version))
    w.raw(bytes(request.natnet_version))
    if form is not ConnectForm.SENDER:
        w.raw(b"\x01" if request.subscribed_data_only else b"\x00")
        w.raw(bytes(request.requested_version))
        w.raw(b"\0" * (2 if form is ConnectForm.PYTHON else 4))
    return encode_packet(message_id, bytes(w.buf))


def encode_request(command: str) -> bytes:
    """A NAT_REQUEST packet."""
    return encode_packet(MessageId.REQUEST, command.encode("ascii") + b"\0")


def encode_response(value: int | float | str) -> bytes:
    """A NAT_RESPONSE packet: int32, float32 or a NUL-terminated string."""
    if isinstance(value, str):
        payload = value.encode("utf-8") + b"\0"
    elif isinstance(value, int):
        payload = struct.pack("<i", value)
    else:
        payload = struct.pack("<f", value)
    return encode_packet(MessageId.RESPONSE, payload)


def encode_echo_request(client_timestamp: int) -> bytes:
    """A NAT_ECHOREQUEST packet."""
    return encode_packet(MessageId.ECHO_REQUEST, struct.pack("<Q", client_timestamp))


def encode_echo_response(client_timestamp: int, server_ticks: int) -> bytes:
    """A NAT_ECHORESPONSE packet."""
    return encode_packet(
        MessageId.ECHO_RESPONSE, struct.pack("<QQ", client_timestamp, server_ticks)
    )


def _payload_end(data: bytes) -> tuple[int, int]:
    if len(data) < HEADER_BYTES:
        raise NatNetDecodeError(f"packet of {len(data)} bytes is shorter than its header")
    message_id, size = _HEADER.unpack_from(data, 0)
    if len(data) != size + HEADER_BYTES:
        raise NatNetDecodeError(
            f"nDataBytes {size} but the packet carries {len(data) - HEADER_BYTES}"
        )
    return message_id, HEADER_BYTES + size


def decode_packet(data: bytes, version: NatNetVersion) -> Message:
    """Decode one datagram; raises NatNetDecodeError on anything malformed."""
    message_id, end = _payload_end(data)
    r = Reader(data, HEADER_BYTES, end)
    message: Message
    if message_id == MessageId.FRAME_OF_DATA:
        return read_frame(data, version, HEADER_BYTES, end)
    if message_id == MessageId.MODEL_DEF:
        return read_model_definitions(data, version, HEADER_BYTES, end)
    if message_id == MessageId.SERVER_INFO:
        message = read_server_info(r)
    elif message_id in (MessageId.CONNECT, MessageId.DISCOVERY):
        message = read_connect(r)
    elif message_id == MessageId.REQUEST:
        message = Request(r.cstr())
        r.pos = r.end  # some senders pad after the NUL
    elif message_id == MessageId.RESPONSE:
        message = Response(r.raw(r.remaining))
    elif message_id == MessageId.ECHO_REQUEST:
        message = EchoRequest(r.u64())
    elif message_id == MessageId.ECHO_RESPONSE:
        message = EchoResponse(r.u64(), r.u64())
    elif message_id in _KNOWN_IDS:
        message = RawMessage(message_id, r.raw(r.remaining))
    else:
        raise NatNetDecodeError(f"unknown message id {message_id}")
    r.expect_end(f"message {message_id}")
    return message
