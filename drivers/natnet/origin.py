"""Which datagrams come from the Motive server: the source-address rule of the NatNet client.

Motive sends everything from its own address (its "Local Interface"): frames from its data
socket (port 1511 in multicast in the recorded session of tests/natnet/vectors; the port of
unicast frames is not documented), replies from its command port (1510), as the capture
shows. So the client accepts:

- frames (NAT_FRAMEOFDATA) from the server's address, any source port;
- every other message (server info, model definitions, responses) only from the server's
  address and command port, the one the client's requests go to.

Anything else (a spoofer on another host, a stray sender, a reply from a port the client
never talked to) is dropped and counted. A sender on Motive's own host with Motive's own
address is out of reach of any address rule; it already controls the server.
"""

from __future__ import annotations

from typing import Final

from drivers.natnet.protocol import MessageId

__all__ = ["ServerOrigin"]

_FRAME_ID: Final = int(MessageId.FRAME_OF_DATA)


class ServerOrigin:
    """The source-address filter for one server. host: its resolved IPv4 address.

    Owned by the client's receive thread (``admits``); other threads only read the counter
    and the last foreign source (each a single attribute write).
    """

    def __init__(self, host: str, command_port: int) -> None:
        self.host = host
        self.command_port = command_port
        self.foreign = 0
        self.last_foreign: tuple[str, int] | None = None

    def admits(self, source: tuple[str, int] | object, data: bytes) -> bool:
        """True if ``data`` from ``source`` (a recvfrom address) is the server's."""
        is_frame = len(data) >= 2 and data[0] == _FRAME_ID and data[1] == 0
        return self.admits_kind(source, is_frame=is_frame)

    def admits_kind(self, source: tuple[str, int] | object, *, is_frame: bool) -> bool:
        """``admits`` for a datagram already known to be a frame or not."""
        if (
            isinstance(source, tuple)
            and len(source) >= 2
            and source[0] == self.host
            and (is_frame or source[1] == self.command_port)
        ):
            return True
        self.foreign += 1
        if isinstance(source, tuple) and len(source) >= 2:
            self.last_foreign = (str(source[0]), int(source[1]))
        return False
