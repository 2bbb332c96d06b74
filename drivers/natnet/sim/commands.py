"""The simulated Motive's command socket: the answer to each datagram a client sends.

A connect or a discovery gets the server info (a connect also registers a unicast
client); a keep-alive refreshes the client and a disconnect drops it; NAT_REQUEST strings
are answered by ``drivers.natnet.sim.requests`` ("Bitstream,X.Y" switches the version);
an echo request gets the server's clock; the model definitions and the last frame are
sent on request. A datagram that does not decode is counted and dropped.
"""

from __future__ import annotations

import logging
import socket
from typing import Protocol

from drivers.natnet.messages import (
    ConnectRequest,
    EchoRequest,
    RawMessage,
    Request,
    ServerInfo,
    decode_packet,
    encode_echo_response,
    encode_packet,
    encode_server_info,
)
from drivers.natnet.models import ModelDefinitions
from drivers.natnet.models_codec import write_model_definitions
from drivers.natnet.protocol import MessageId, NatNetDecodeError, NatNetVersion
from drivers.natnet.sim.clients import Address, UnicastClients
from drivers.natnet.sim.requests import answer_request

__all__ = ["CommandChannel", "Served"]

logger = logging.getLogger(__name__)


class Served(Protocol):
    """What the command channel reads of the server it answers for."""

    @property
    def version(self) -> NatNetVersion: ...

    def time_s(self) -> float: ...

    def server_info(self) -> ServerInfo: ...

    def model_definitions(self) -> ModelDefinitions: ...

    def switch_version(self, version: NatNetVersion) -> None: ...


class CommandChannel:
    """Answers on the command socket for ``server``; unicast clients go in ``clients``.

    Used on the server's thread alone (it writes ``garbled`` and ``last_frame``; other
    threads read them bare). rate_hz, clock_hz: the server's frame rate and high-resolution
    clock. may_switch: whether "Bitstream,X.Y" may change the version (unicast only).
    """

    def __init__(
        self,
        server: Served,
        clients: UnicastClients,
        *,
        rate_hz: float,
        clock_hz: int,
        may_switch: bool,
    ) -> None:
        self._server = server
        self._clients = clients
        self._rate_hz = rate_hz
        self._clock_hz = clock_hz
        self._may_switch = may_switch
        self.garbled = 0  # datagrams that did not decode
        self.last_frame: bytes | None = None  # the newest frame packet, for a request of it

    def serve(self, sock: socket.socket) -> None:
        """Answer every datagram waiting on ``sock`` (non-blocking)."""
        while True:
            try:
                data, address = sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                logger.debug("command receive failed: %s", exc)
                return
            try:
                reply = self._answer(data, address)
            except NatNetDecodeError as exc:
                self.garbled += 1
                logger.debug("garbled request from %s: %s", address, exc)
                continue
            if reply is not None:
                try:
                    sock.sendto(reply, address)
                except OSError as exc:
                    logger.debug("reply to %s failed: %s", address, exc)

    def _answer(self, data: bytes, address: Address) -> bytes | None:
        server = self._server
        message = decode_packet(data, server.version)
        now = server.time_s()
        if isinstance(message, ConnectRequest):
            if data[0] == MessageId.CONNECT:
                self._clients.connect(address, now)
            return encode_server_info(server.server_info())
        if isinstance(message, Request):
            reply, wanted = answer_request(
                message.command, rate_hz=self._rate_hz, version=server.version,
                may_switch=self._may_switch,
            )  # fmt: skip
            if wanted is not None:
                server.switch_version(wanted)
            return reply
        if isinstance(message, EchoRequest):
            ticks = int((now + 1.0) * self._clock_hz)
            return encode_echo_response(message.client_timestamp, ticks)
        if not isinstance(message, RawMessage):
            return None
        kind = message.message_id
        if kind == MessageId.KEEP_ALIVE:
            self._clients.heard(address, now)
        elif kind == MessageId.DISCONNECT:
            self._clients.disconnect(address)
        elif kind == MessageId.REQUEST_MODEL_DEF:
            payload = write_model_definitions(server.model_definitions(), server.version)
            return encode_packet(MessageId.MODEL_DEF, payload)
        elif kind == MessageId.REQUEST_FRAME_OF_DATA:
            return self.last_frame or None
        return None
