"""What went wrong with zenoh, in words a user can act on (zenoh 1.x's messages, mapped).

Measured with zenoh 1.10: a taken listen port says "Address already in use"; a bad port
"invalid port value"; an unknown protocol "Unicast not supported for foo protocol"; a
client-mode session that cannot connect, "Unable to connect to any of [...]", whether nothing
listens there or the credentials were refused (a TCP probe tells the two apart); a
peer-mode session opens anyway and simply has no peers. A query that the daemon's access
control denies gets no reply at all, not an error reply, and its querier never matches: the
robot's liveliness token is still visible, which is how a denial is told from no daemon.
"""

from __future__ import annotations

import json
import re
import socket
from collections.abc import Sequence
from typing import Final

import zenoh

from qbotd.telemetry.endpoints import check_endpoint, host_port
from qbotd.telemetry.errors import (
    AccessDeniedError,
    AuthenticationError,
    EndpointInUseError,
    NoReplyError,
    NotConnectedError,
    TelemetryConfigError,
    TelemetryError,
)
from qbotd.telemetry.keys import RobotKeys

__all__ = [
    "connected",
    "endpoints_of",
    "explain_no_answer",
    "not_connected",
    "open_session",
    "zenoh_message",
]

_PROBE_S: Final = 0.5
_CANNOT_OPEN: Final = "cannot open zenoh session"
_SOURCE: Final = re.compile(r"\s+at /\S+\.rs:\d+\.?")
_BOUND: Final = re.compile(r"bound to (\S+?):? ")
_ENDPOINT_ERRORS: Final = ("invalid port", "not supported for", "lookup address", "Invalid")


def zenoh_message(exc: BaseException) -> str:
    """A zenoh error's text on one line, without its Rust source locations."""
    return " ".join(_SOURCE.sub("", str(exc)).split())[:300]


def endpoints_of(config: zenoh.Config, which: str) -> list[str]:
    try:
        value = json.loads(config.get_json(f"{which}/endpoints"))
    except (zenoh.ZError, ValueError):
        return []
    if isinstance(value, dict):  # per-mode endpoints: {"peer": [...], "router": [...]}
        return [e for v in value.values() if isinstance(v, list) for e in v]
    return [e for e in value if isinstance(e, str)] if isinstance(value, list) else []


def _accepts_tcp(endpoint: str) -> bool:
    try:
        check_endpoint(endpoint, "connect", listen=False)
    except TelemetryConfigError:
        return False
    address = host_port(endpoint)
    if address is None or not endpoint.startswith(("tcp/", "tls/", "ws/")):
        return False
    try:
        with socket.create_connection(address, timeout=_PROBE_S):
            return True
    except OSError:
        return False


def not_connected(endpoints: Sequence[str]) -> TelemetryError:
    """Why a session reached nobody: refused credentials, or nothing listening."""
    shown = ", ".join(endpoints) or "no endpoint"
    for endpoint in endpoints:
        if _accepts_tcp(endpoint):
            return AuthenticationError(
                f"{endpoint} accepts connections but refused this zenoh session: wrong or "
                "missing credentials (transport/auth/usrpwd in the zenoh config)"
            )
    return NotConnectedError(f"nothing answers at {shown} (is the daemon running there?)")


def open_session(config: zenoh.Config) -> zenoh.Session:
    """zenoh.open, with its failure named: address in use, bad endpoint, auth, nobody there."""
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        message = zenoh_message(exc)
        if "Address already in use" in message:
            bound = _BOUND.search(message)
            where = bound.group(1) if bound else ", ".join(endpoints_of(config, "listen"))
            raise EndpointInUseError(
                f"{_CANNOT_OPEN}: {where} is already in use (is another qbotd listening "
                "there? choose another endpoint with [telemetry] listen or qbotd sim "
                "--zenoh-listen)"
            ) from None
        if any(marker in message for marker in _ENDPOINT_ERRORS):
            raise TelemetryConfigError(f"{_CANNOT_OPEN}: invalid endpoint: {message}") from None
        if "Unable to connect" in message:
            error = not_connected(endpoints_of(config, "connect"))
            raise type(error)(f"{_CANNOT_OPEN}: {error}") from None
        raise TelemetryError(f"{_CANNOT_OPEN}: {message}") from None


def connected(session: zenoh.Session) -> bool:
    """Whether the session has a transport to any peer or router."""
    info = session.info
    return bool(list(info.peers_zid()) or list(info.routers_zid()))


def explain_no_answer(
    session: zenoh.Session, key: str, robot_id: str, endpoints: Sequence[str], timeout_s: float
) -> TelemetryError:
    """Why no queryable on ``key`` was found: not connected, access denied, or no daemon."""
    if not connected(session):
        return not_connected(endpoints)
    alive_key = RobotKeys(robot_id).alive
    replies = session.liveliness().get(alive_key, timeout=min(timeout_s, _PROBE_S))
    if any(reply.ok is not None for reply in replies):
        # Through a router (client mode) its policy may be the one that denied.
        via_router = bool(list(session.info.routers_zid()))
        whose = "the router's or the daemon's" if via_router else "the daemon's"
        return AccessDeniedError(
            f"robot {robot_id!r} is alive but {key} is not open to this session: access "
            f"denied by {whose} zenoh access control (use credentials allowed to query "
            "it, e.g. deploy/zenoh/operator.json5 to command)"
        )
    return NoReplyError(
        f"no daemon with robot id {robot_id!r} answers on {key} within {timeout_s:g} s "
        "(qbotctl list shows the robots alive)"
    )
