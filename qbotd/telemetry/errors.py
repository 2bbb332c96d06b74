"""Errors of the telemetry layer: each names what failed, so a user knows what to fix.

TelemetryError(RuntimeError)
├── TelemetryConfigError(TelemetryError, ValueError)   bad endpoint, robot id, config file syntax
├── EndpointInUseError(TelemetryError, OSError)        a listen address is taken
├── RobotIdTakenError(TelemetryError)                  another daemon serves this robot id
├── CommandError(TelemetryError, ValueError)           a command payload failed validation
└── NoReplyError(TelemetryError, TimeoutError)         no daemon answered within the timeout
    ├── NotConnectedError(NoReplyError, ConnectionError)   nothing answers at the endpoints
    ├── AuthenticationError(NoReplyError, PermissionError) our credentials were refused
    └── AccessDeniedError(NoReplyError, PermissionError)   the daemon's access control hides it
"""

from __future__ import annotations

__all__ = [
    "AccessDeniedError",
    "AuthenticationError",
    "CommandError",
    "EndpointInUseError",
    "NoReplyError",
    "NotConnectedError",
    "RobotIdTakenError",
    "TelemetryConfigError",
    "TelemetryError",
]


class TelemetryError(RuntimeError):
    """Base of every error raised by qbotd.telemetry."""


class TelemetryConfigError(TelemetryError, ValueError):
    """A zenoh setting, robot id or configuration file is unusable."""


class EndpointInUseError(TelemetryError, OSError):
    """A listen endpoint's address is already in use (another process listens there)."""


class NoReplyError(TelemetryError, TimeoutError):
    """No daemon replied to a query before the timeout."""


class NotConnectedError(NoReplyError, ConnectionError):
    """The session reached nothing at its connect endpoints."""


class AuthenticationError(NoReplyError, PermissionError):
    """The endpoint accepts connections but refused this session's credentials."""


class AccessDeniedError(NoReplyError, PermissionError):
    """The daemon is there, but its access control keeps this query from it."""


class RobotIdTakenError(TelemetryError):
    """Another daemon on the zenoh network already serves this robot id."""


class CommandError(TelemetryError, ValueError):
    """A command payload is malformed; the message names the problem."""
