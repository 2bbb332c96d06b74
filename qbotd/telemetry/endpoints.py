"""Zenoh endpoint syntax, checked before zenoh sees it: ``PROTO/HOST:PORT`` (or a socket path).

zenoh's own errors for a bad endpoint come late (when the session opens) and without the
setting's name; :func:`check_endpoint` raises TelemetryConfigError naming the key instead.
"""

from __future__ import annotations

import argparse
import re
from typing import Final

from qbotd.telemetry.errors import TelemetryConfigError

__all__ = ["IP_PROTOCOLS", "check_endpoint", "connect_endpoint", "host_port", "listen_endpoint"]

IP_PROTOCOLS: Final = ("tcp", "udp", "tls", "quic", "ws")
PATH_PROTOCOLS: Final = ("unixsock-stream",)
_HOST: Final = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.\-]*)$")


def host_port(endpoint: str) -> tuple[str, int] | None:
    """(host, port) of an IP endpoint that passed :func:`check_endpoint`; None otherwise."""
    proto, _, rest = endpoint.partition("/")
    if proto not in IP_PROTOCOLS:
        return None
    host, _, port = rest.split("?")[0].split("#")[0].rpartition(":")
    return host.strip("[]"), int(port)


def check_endpoint(endpoint: object, key: str, *, listen: bool) -> str:
    """``endpoint`` if it is a valid zenoh endpoint; else TelemetryConfigError naming ``key``.

    listen: whether it is a listen endpoint (port 0, any free port, is allowed there).
    """
    known = ", ".join((*IP_PROTOCOLS, *PATH_PROTOCOLS))
    example = "tcp/127.0.0.1:7447"
    if not isinstance(endpoint, str):
        raise TelemetryConfigError(f"{key}: {endpoint!r} is not a string like {example}")
    shown = repr(endpoint[:80])
    proto, slash, rest = endpoint.partition("/")
    if not slash or proto not in (*IP_PROTOCOLS, *PATH_PROTOCOLS):
        raise TelemetryConfigError(
            f"{key}: {shown} is not a zenoh endpoint like {example} (protocols: {known})"
        )
    address = rest.split("?")[0].split("#")[0]
    if proto in PATH_PROTOCOLS:
        if not address:
            raise TelemetryConfigError(f"{key}: {shown} names no socket path")
        return endpoint
    host, colon, port = address.rpartition(":")
    if not colon or not _HOST.match(host):
        raise TelemetryConfigError(f"{key}: {shown} must be {proto}/HOST:PORT, e.g. {example}")
    lowest = 0 if listen else 1
    if not port.isdigit() or not lowest <= int(port) <= 65535:
        raise TelemetryConfigError(
            f"{key}: {shown} has port {port[:12]!r}; a port is {lowest} to 65535"
        )
    return endpoint


def listen_endpoint(text: str) -> str:
    """argparse type for a listen endpoint option (``--zenoh-listen``)."""
    try:
        return check_endpoint(text, "endpoint", listen=True).strip()
    except TelemetryConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("endpoint: ")) from None


def connect_endpoint(text: str) -> str:
    """argparse type for a connect endpoint option (``qbotctl --connect``)."""
    try:
        return check_endpoint(text, "endpoint", listen=False).strip()
    except TelemetryConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("endpoint: ")) from None
