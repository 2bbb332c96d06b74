"""A pseudo-terminal whose slave side is published under a symlink, as udev does for /dev/kobuki."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import logging
import os
import struct
import termios
import tty
from pathlib import Path

__all__ = ["PtyLink"]

logger = logging.getLogger(__name__)

# What one read of the host's bytes takes at least (more if more is queued).
_READ_SIZE = 4096


class PtyLink:
    """The device end of a simulated serial line.

    open() creates a raw pty and points ``link_path`` at its slave; close() removes the
    link (if it still points at this pty) and closes both ends, which a client sees as
    an unplug. The master is non-blocking: writes that do not fit are dropped and
    counted, as a real device keeps streaming whether or not anyone reads.
    """

    def __init__(self, link_path: str | os.PathLike[str]) -> None:
        self.link_path = Path(link_path)
        self._master: int | None = None
        self._slave: int | None = None
        self.device_path: str | None = None
        self.dropped_bytes = 0

    @property
    def is_open(self) -> bool:
        return self._master is not None

    def open_fd(self) -> int:
        """The pty's device end (the standby pacer gets a copy of it); raises if closed."""
        if self._master is None:
            raise OSError("the pty is not open")
        return self._master

    def open(self) -> str:
        """Create the pty and the link; returns the slave device path."""
        master, slave = os.openpty()
        # Raw at once: with echo on, the device would read its own feedback back.
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self.device_path = os.ttyname(slave)
        tmp = self.link_path.with_name(f".{self.link_path.name}.{os.getpid()}.tmp")
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        os.symlink(self.device_path, tmp)
        os.replace(tmp, self.link_path)
        logger.info("pty %s linked at %s", self.device_path, self.link_path)
        return self.device_path

    def close(self) -> None:
        if self._master is None:
            return
        with contextlib.suppress(OSError):
            if os.readlink(self.link_path) == self.device_path:
                self.link_path.unlink()
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None
        logger.info("pty %s closed", self.device_path)

    def read_available(self) -> bytes:
        """Everything the client has written so far (non-blocking): one ioctl, and one
        read when something is queued."""
        if self._master is None:
            return b""
        # Read only what is queued: a read that finds the queue empty waits, even on a
        # non-blocking fd, for the kernel worker that moves the client's bytes into it
        # (n_tty_read -> tty_buffer_flush_work). Under CPU load that worker ran 50 to
        # 360 ms late and the firmware's feedback stalled with it.
        queued = _queued_bytes(self._master)
        if not queued:
            return b""
        try:
            return os.read(self._master, max(queued, _READ_SIZE))
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno == errno.EIO:  # no client has the slave open: nothing to read
                return b""
            raise

    def write(self, data: bytes) -> None:
        """Write what fits; drop (and count) the rest."""
        if self._master is None:
            self.dropped_bytes += len(data)
            return
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._master, view)
            except (BlockingIOError, OSError):
                self.dropped_bytes += len(view)
                return
            view = view[n:]


def _queued_bytes(fd: int) -> int:
    """Bytes readable from ``fd`` now (TIOCINQ), without waiting for pending input."""
    try:
        return int(struct.unpack("i", fcntl.ioctl(fd, termios.TIOCINQ, b"\0\0\0\0"))[0])
    except OSError:
        return 1  # let the read report the error
