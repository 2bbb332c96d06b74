"""Errors of the telemetry layer: each names what failed, so a user knows what to fix.

TelemetryError(RuntimeError)
├── TelemetryConfigError(TelemetryError, ValueError)   bad endpoint, robot id, config file syntax
├── EndpointInUseError(TelemetryError, OSError)        a listen address is taken
├── NotConnectedError(TelemetryError, ConnectionError) nothing answers at the connect endpoints
├── AuthenticationError(TelemetryError, PermissionError) the peer refused our credentials
├── AccessDeniedError(TelemetryError, PermissionError)   the daemon's access control hides it
├── RobotIdTakenError(TelemetryError)                  another daemon serves this robot id
├── CommandError(TelemetryError, ValueError)           a command payload failed validation
└── NoReplyError(TelemetryError, TimeoutError)         no daemon answered within the timeout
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


class NotConnectedError(TelemetryError, ConnectionError):
    """The session reached nothing at its connect endpoints."""


class AuthenticationError(TelemetryError, PermissionError):
    """The endpoint accepts connections but refused this session's credentials."""


class AccessDeniedError(TelemetryError, PermissionError):
    """The daemon is there, but its access control keeps this query from it."""


class RobotIdTakenError(TelemetryError):
    """Another daemon on the zenoh network already serves this robot id."""


class CommandError(TelemetryError, ValueError):
    """A command payload is malformed; the message names the problem."""


class NoReplyError(TelemetryError, TimeoutError):
    """No daemon replied to a query before the timeout."""
