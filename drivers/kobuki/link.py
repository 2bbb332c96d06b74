"""The Kobuki's byte port and its one owner: opened, read and closed by the reception
thread, written by the transmission thread, never both at once."""

from __future__ import annotations

import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial

from drivers.errors import DriverError
from drivers.hal import Port

__all__ = ["PortLink", "Read", "WriteOutcome"]

logger = logging.getLogger(__name__)


class WriteOutcome(enum.Enum):
    OK = "ok"
    TIMEOUT = "timeout"  # the other end is not reading: not a lost link
    BROKEN = "broken"  # the port failed: the reception thread reopens it
    NO_PORT = "no port"


@dataclass(frozen=True, slots=True)
class Read:
    """One read: what came back and when it started and ended (monotonic seconds);
    timeout_s is how long the port waits for a first byte (0 if unknown)."""

    data: bytes
    started_s: float
    ended_s: float
    timeout_s: float


class LinkLost(Exception):
    """The port failed under a read; the message says how."""


class PortLink:
    """Holds the port object. open/read/close: reception thread only; write: transmission
    thread only; open, close and write hold the I/O lock, so a write never meets a closed
    (or half-replaced) port. The counters are written only by the transmission thread.
    """

    def __init__(self, opener: Callable[[], Port]) -> None:
        self._opener = opener
        self._io_lock = threading.Lock()
        self._port: Port | None = None
        self.write_errors = 0
        self.write_timeouts = 0

    @property
    def connected(self) -> bool:
        return self._port is not None

    def open(self) -> str | None:
        """Open the port; the reason on failure, None on success."""
        try:
            port = self._opener()
        except (DriverError, OSError, ValueError) as exc:
            return f"open failed: {exc}"
        reset = getattr(port, "reset_input_buffer", None)
        try:
            if reset is not None:
                reset()  # stale bytes queued while nobody was reading
        except OSError as exc:
            logger.debug("reset_input_buffer: %s", exc)
        with self._io_lock:
            self._port = port
        return None

    def read(self) -> Read | None:
        """Read what is waiting (at least one byte, or until the port's timeout); None
        with no port. Raises LinkLost when the port fails."""
        port = self._port
        if port is None:
            return None
        timeout_s = float(getattr(port, "timeout", 0.0) or 0.0)
        started = time.monotonic()
        try:
            waiting = int(getattr(port, "in_waiting", 0) or 0)
            data = port.read(max(1, waiting))
        except (OSError, TypeError, ValueError) as exc:
            # pyserial raises SerialException (an OSError) on unplug; TypeError and
            # ValueError come from its posix backend when the fd vanished under it.
            raise LinkLost(f"read failed: {exc}") from exc
        return Read(data, started, time.monotonic(), timeout_s)

    def write(self, data: bytes) -> tuple[WriteOutcome, str]:
        """Write ``data``; the outcome and, unless OK, why."""
        with self._io_lock:
            port = self._port
            if port is None:
                return WriteOutcome.NO_PORT, "no port"
            try:
                port.write(data)
            except serial.SerialTimeoutException as exc:
                self.write_timeouts += 1
                return WriteOutcome.TIMEOUT, f"write timed out: {exc}"
            except (OSError, TypeError, ValueError) as exc:
                self.write_errors += 1
                return WriteOutcome.BROKEN, f"write failed: {exc}"
        return WriteOutcome.OK, ""

    def close(self, *, flush: bool = False) -> None:
        """Close the port (after any write under way); idempotent."""
        with self._io_lock:
            port, self._port = self._port, None
            if port is None:
                return
            try:
                if flush and (flush_port := getattr(port, "flush", None)) is not None:
                    flush_port()
                port.close()
            except (OSError, TypeError, ValueError) as exc:
                logger.debug("closing the port: %s", exc)
