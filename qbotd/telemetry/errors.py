"""Errors of the telemetry layer.

TelemetryError(RuntimeError)
├── TelemetryConfigError(TelemetryError, ValueError)   bad endpoint, robot id or config file
├── CommandError(TelemetryError, ValueError)           a command payload failed validation
└── NoReplyError(TelemetryError, TimeoutError)         no daemon answered within the timeout
"""

from __future__ import annotations

__all__ = ["CommandError", "NoReplyError", "TelemetryConfigError", "TelemetryError"]


class TelemetryError(RuntimeError):
    """Base of every error raised by qbotd.telemetry."""


class TelemetryConfigError(TelemetryError, ValueError):
    """A zenoh setting, robot id or configuration file is unusable."""


class CommandError(TelemetryError, ValueError):
    """A command payload is malformed; the message names the problem."""


class NoReplyError(TelemetryError, TimeoutError):
    """No daemon replied to a query before the timeout."""
