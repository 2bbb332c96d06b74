"""The Kobuki's byte port and its one owner: opened, read and closed by the reception
thread, written by the transmission thread, never both at once.

A plain pyserial port on a descriptor (a tty or pty, not loop:// or spy://) is read and
written on its descriptor: one select and one read take everything waiting (a whole
packet, usually), where pyserial's read(n) selects again for every chunk; a write that
fits goes out in one write, where pyserial then selects for writability too. Other ports
go through their own read and write.
"""

from __future__ import annotations

import contextlib
import enum
import logging
import os
import select
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial
import serial.serialposix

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


# Larger than anything a base sends between two reads (a packet is 70 to 100 bytes).
_READ_SIZE = 4096


def _descriptor(port: Port) -> int | None:
    """The port's descriptor if reading and writing it directly is what the port does."""
    cls = type(port)
    posix = serial.serialposix.Serial
    if not (issubclass(cls, posix) and cls.read is posix.read and cls.write is posix.write):
        return None
    fd = getattr(port, "fd", None)
    return fd if isinstance(fd, int) else None


class PortLink:
    """Holds the port object. open/read/close/shutdown: reception thread only; write:
    transmission thread only; interrupt: any thread. open, close and write hold the I/O
    lock, so a write never meets a closed (or half-replaced) port. The counters are
    written only by the transmission thread.
    """

    def __init__(self, opener: Callable[[], Port]) -> None:
        self._opener = opener
        self._io_lock = threading.Lock()
        self._port: Port | None = None
        self._fd: int | None = None  # the port's descriptor, if read and written directly
        # interrupt() writes a byte here to end a read early (closing, a broken write).
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._wake_lock = threading.Lock()  # interrupt() never writes a closed pipe
        self._shut = False
        self.write_errors = 0
        self.write_timeouts = 0
        self.writes = 0  # write() calls that reached a port; transmission thread only
        self.reads = 0  # read() calls that reached a port; reception thread only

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
            self._port, self._fd = port, _descriptor(port)
        return None

    def read(self, timeout_s: float) -> Read | None:
        """Read what is waiting, waiting for it at most ``timeout_s`` (a port read through
        its own read waits for its own timeout instead) or until interrupt(); None with
        no port. Raises LinkLost when the port fails."""
        port, fd = self._port, self._fd
        if port is None:
            return None
        self.reads += 1
        if fd is not None:
            return self._read_descriptor(fd, timeout_s)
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

    def _read_descriptor(self, fd: int, timeout_s: float) -> Read:
        started = time.monotonic()
        data = b""
        try:
            ready, _, _ = select.select([fd, self._wake_r], [], [], timeout_s)
            if self._wake_r in ready:
                with contextlib.suppress(BlockingIOError):
                    os.read(self._wake_r, 64)
            if fd in ready:
                data = os.read(fd, _READ_SIZE)
                if not data:
                    # As pyserial: a device that vanished reads ready but empty.
                    raise LinkLost("read failed: the device reports data but returned none")
        except BlockingIOError:
            data = b""
        except (OSError, ValueError) as exc:
            raise LinkLost(f"read failed: {exc}") from exc
        return Read(data, started, time.monotonic(), timeout_s)

    def interrupt(self) -> None:
        """End a read under way (or the next one) early; any thread."""
        with self._wake_lock, contextlib.suppress(OSError):  # full: a wake is pending
            if not self._shut:
                os.write(self._wake_w, b"!")

    def write(self, data: bytes) -> tuple[WriteOutcome, str]:
        """Write ``data``; the outcome and, unless OK, why."""
        with self._io_lock:
            port = self._port
            if port is None:
                return WriteOutcome.NO_PORT, "no port"
            self.writes += 1
            try:
                if self._fd is not None:
                    data = data[self._write_descriptor(self._fd, data):]
                    if not data:
                        return WriteOutcome.OK, ""
                port.write(data)  # the rest, waiting for room (at most the write timeout)
            except serial.SerialTimeoutException as exc:
                self.write_timeouts += 1
                return WriteOutcome.TIMEOUT, f"write timed out: {exc}"
            except (OSError, TypeError, ValueError) as exc:
                self.write_errors += 1
                return WriteOutcome.BROKEN, f"write failed: {exc}"
        return WriteOutcome.OK, ""

    @staticmethod
    def _write_descriptor(fd: int, data: bytes) -> int:
        """Write what fits now; how many bytes that was."""
        try:
            return os.write(fd, data)
        except BlockingIOError:
            return 0

    def close(self, *, flush: bool = False) -> None:
        """Close the port (after any write under way); idempotent."""
        with self._io_lock:
            port, self._port, self._fd = self._port, None, None
            if port is None:
                return
            try:
                if flush and (flush_port := getattr(port, "flush", None)) is not None:
                    flush_port()
                port.close()
            except (OSError, TypeError, ValueError) as exc:
                logger.debug("closing the port: %s", exc)

    def shutdown(self) -> None:
        """Close the port and the interrupt pipe, for good (the reception thread, last)."""
        self.close(flush=True)
        with self._wake_lock:
            self._shut = True
            for fd in (self._wake_r, self._wake_w):
                with contextlib.suppress(OSError):
                    os.close(fd)
