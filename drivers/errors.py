"""Errors of the driver layer.

    DriverError (OSError)
    ├── NotConnectedError      the device or socket is not open (unplugged, not yet connected)
    ├── DeviceTimeoutError     the device stopped answering within its deadline
    └── FrameError (also ValueError)
        bytes on the wire that do not form a valid packet; each codec subclasses it
        (KobukiFrameError, NatNetDecodeError) so callers can catch one protocol or all.

Codecs raise only their FrameError subclass on bad input; drivers count and drop such
packets and never let the error reach the control loop.
"""

from __future__ import annotations

__all__ = ["DeviceTimeoutError", "DriverError", "FrameError", "NotConnectedError"]


class DriverError(OSError):
    """Base of every error raised by a driver."""


class NotConnectedError(DriverError):
    """The device or socket is not open."""


class DeviceTimeoutError(DriverError):
    """The device did not answer in time."""


class FrameError(DriverError, ValueError):
    """Bytes that do not decode to a valid packet."""
