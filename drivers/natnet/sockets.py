"""UDP socket setup for the NatNet client: command socket, unicast or multicast data socket."""

from __future__ import annotations

import logging
import socket
from typing import Final

from drivers.natnet.arrival import enable_arrival_stamps

__all__ = ["open_command_socket", "open_data_socket"]

logger = logging.getLogger(__name__)
RCVBUF_BYTES: Final = 1 << 20


def _udp(rcvbuf_bytes: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf_bytes)
    except OSError as exc:  # a small net.core.rmem_max is not fatal
        logger.warning("could not set SO_RCVBUF to %d: %s", rcvbuf_bytes, exc)
    enable_arrival_stamps(sock)  # frames are timed by their arrival (drivers.natnet.arrival)
    sock.setblocking(False)
    return sock


def open_command_socket(local_interface: str, *, rcvbuf_bytes: int = RCVBUF_BYTES) -> socket.socket:
    """A socket on an ephemeral port of ``local_interface``; commands go out and replies (and,
    in unicast, frames) come back to it."""
    sock = _udp(rcvbuf_bytes)
    sock.bind((local_interface, 0))
    return sock


def open_data_socket(
    local_interface: str,
    data_port: int,
    multicast_group: str | None,
    *,
    rcvbuf_bytes: int = RCVBUF_BYTES,
) -> socket.socket:
    """The data socket: joined to ``multicast_group`` on ``local_interface`` (address reuse on,
    so several clients share a host), or in unicast bound to ``data_port`` of the interface
    (ephemeral if that port is taken)."""
    sock = _udp(rcvbuf_bytes)
    if hasattr(socket, "SO_REUSEPORT"):
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        except OSError:
            pass
    if multicast_group is None:
        try:
            sock.bind((local_interface, data_port))
        except OSError as exc:
            logger.info(
                "data port %d busy (%s); unicast data socket on an ephemeral port", data_port, exc
            )
            sock.bind((local_interface, 0))
        return sock
    try:
        # Binding the group address filters out other groups' traffic on the same port.
        sock.bind((multicast_group, data_port))
        membership = socket.inet_aton(multicast_group) + socket.inet_aton(local_interface)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
    except OSError:
        sock.close()
        raise
    return sock
