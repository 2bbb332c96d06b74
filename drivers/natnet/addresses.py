"""The addresses a NatNet client is given: checked once, with one clear line each.

Syntax (no network, no machine state): ``check_host`` (an IPv4 address or a host name),
``check_ipv4``, ``check_multicast_group``. This machine: ``resolve_ipv4`` (the server's
name to the address its datagrams come from) and ``check_local_address`` (an address
of one of this machine's network cards).

    NatNetAddressError (DriverError, ValueError): the message names the value, not a key;
    callers that know the key (qbotd's config) prefix it.
"""

from __future__ import annotations

import errno
import ipaddress
import re
import socket
from typing import Final

from drivers.errors import DriverError

__all__ = [
    "NatNetAddressError",
    "check_host",
    "check_ipv4",
    "check_local_address",
    "check_multicast_group",
    "resolve_ipv4",
]

_LABEL: Final = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")
MAX_HOST_NAME_CHARS: Final = 253


class NatNetAddressError(DriverError, ValueError):
    """An address that is malformed, does not resolve, or is not this machine's."""


def check_ipv4(text: str) -> ipaddress.IPv4Address:
    """``text`` as a dotted-quad IPv4 address (raises NatNetAddressError)."""
    try:
        return ipaddress.IPv4Address(text)
    except ValueError:
        raise NatNetAddressError(f"{text!r} is not an IPv4 address like 192.168.1.10") from None


def check_multicast_group(text: str) -> ipaddress.IPv4Address:
    """``text`` as an IPv4 multicast group (224.0.0.0 to 239.255.255.255)."""
    address = check_ipv4(text)
    if not address.is_multicast:
        raise NatNetAddressError(
            f"{text!r} is not a multicast address (224.0.0.0 to 239.255.255.255; Motive's "
            "default is 239.255.42.99)"
        )
    return address


def check_host(text: str) -> str:
    """``text`` if it is an IPv4 address or a well-formed host name (not resolved here)."""
    try:
        check_ipv4(text)
        return text
    except NatNetAddressError:
        pass
    name = text[:-1] if text.endswith(".") else text
    labels = name.split(".")
    looks_numeric = all(label.isdigit() for label in labels)
    if (
        not name
        or len(name) > MAX_HOST_NAME_CHARS
        or looks_numeric
        or not all(_LABEL.match(label) for label in labels)
    ):
        raise NatNetAddressError(f"{text!r} is neither an IPv4 address nor a host name")
    return text


def resolve_ipv4(host: str) -> str:
    """The IPv4 address ``host`` names (a literal is returned as is)."""
    check_host(host)
    try:
        infos = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as exc:
        reason = exc.strerror if isinstance(exc, socket.gaierror) else str(exc)
        raise NatNetAddressError(f"cannot resolve {host!r} to an IPv4 address: {reason}") from None
    return str(infos[0][4][0])


def check_local_address(text: str) -> str:
    """``text`` if it is an IPv4 address of one of this machine's interfaces (a UDP socket can
    bind to it); 0.0.0.0 (any interface) is accepted."""
    check_ipv4(text)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind((text, 0))
        except OSError as exc:
            if exc.errno == errno.EADDRNOTAVAIL:
                raise NatNetAddressError(
                    f"no network interface of this machine has the address {text} (see `ip -4 "
                    "addr`; give the address of the card facing Motive)"
                ) from None
            raise NatNetAddressError(f"cannot bind to {text}: {exc.strerror}") from None
    return text
