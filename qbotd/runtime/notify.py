"""The systemd notify protocol, sent directly: one datagram per message to $NOTIFY_SOCKET.

Without NOTIFY_SOCKET (not started by systemd) every call is a no-op. With it, sends are
non-blocking and never raise: a failure is counted, logged once as a warning (then at
debug level), and the call returns False. The watchdog interval comes from WATCHDOG_USEC,
honoured only when WATCHDOG_PID is unset or names this process.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Mapping
from typing import Final

__all__ = ["Notifier"]

logger = logging.getLogger(__name__)

MAX_STATUS_CHARS: Final = 200


def _address(value: str) -> str | None:
    """The socket address for a NOTIFY_SOCKET value: a path, or '@name' -> abstract."""
    if value.startswith("@") and len(value) > 1:
        return "\0" + value[1:]
    if value.startswith("/"):
        return value
    return None


class Notifier:
    """Sends READY=1, WATCHDOG=1, STATUS=..., STOPPING=1 to the service manager.

    address: the socket address (a filesystem path, or a leading NUL for the abstract
        namespace), or None for a disabled notifier.
    watchdog_timeout_s: the manager's watchdog timeout, or None when there is none.
    Build it with ``from_env()``; call ``close()`` at exit.
    """

    def __init__(self, address: str | None, *, watchdog_timeout_s: float | None = None) -> None:
        self._address = address
        self._watchdog_timeout_s = watchdog_timeout_s
        self._sock: socket.socket | None = None
        self._last_kick_s = -float("inf")
        self.sent = 0
        self.errors = 0
        if address is not None:
            try:
                self._sock = socket.socket(
                    socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC | socket.SOCK_NONBLOCK
                )
            except OSError as exc:
                self._failed(exc)

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Notifier:
        """Read NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID (``os.environ`` by default)."""
        env = os.environ if environ is None else environ
        raw = env.get("NOTIFY_SOCKET", "")
        address = _address(raw) if raw else None
        if raw and address is None:
            logger.warning("NOTIFY_SOCKET=%r is not a path or @abstract name; not notifying", raw)
        return cls(address, watchdog_timeout_s=_watchdog_timeout_s(env))

    @property
    def enabled(self) -> bool:
        """True when notifications go somewhere."""
        return self._sock is not None

    def watchdog_timeout_s(self) -> float | None:
        """The manager's watchdog timeout (WatchdogSec=), or None."""
        return self._watchdog_timeout_s

    def watchdog_interval_s(self) -> float | None:
        """How often to send WATCHDOG=1: half the timeout, as sd_watchdog_enabled(3) advises."""
        if self._watchdog_timeout_s is None:
            return None
        return self._watchdog_timeout_s / 2.0

    def notify(self, message: str) -> bool:
        """Send one raw message ("KEY=VALUE" lines); True if it left this process."""
        sock = self._sock
        if sock is None or self._address is None:
            return False
        try:
            sock.sendto(message.encode("utf-8", "replace"), self._address)
        except (OSError, ValueError) as exc:  # ValueError: an address the kernel cannot take
            self._failed(exc)
            return False
        self.sent += 1
        return True

    def ready(self, status: str | None = None) -> bool:
        """READY=1 (start-up finished), with an optional STATUS line."""
        return self.notify("READY=1" if status is None else f"READY=1\nSTATUS={_clean(status)}")

    def status(self, text: str) -> bool:
        """STATUS=text, shown by ``systemctl status`` (newlines folded, length capped)."""
        return self.notify(f"STATUS={_clean(text)}")

    def watchdog(self) -> bool:
        """WATCHDOG=1: the keep-alive ping."""
        return self.notify("WATCHDOG=1")

    def kick(self, now_s: float) -> bool:
        """WATCHDOG=1 at most once per ``watchdog_interval_s()``; call it from every tick.

        ``now_s`` is the loop's monotonic time. Returns True when a ping was sent.
        """
        interval_s = self.watchdog_interval_s()
        if interval_s is None or self._sock is None or now_s - self._last_kick_s < interval_s:
            return False
        self._last_kick_s = now_s
        return self.watchdog()

    def stopping(self, status: str | None = None) -> bool:
        """STOPPING=1 (shutdown has begun)."""
        if status is None:
            return self.notify("STOPPING=1")
        return self.notify(f"STOPPING=1\nSTATUS={_clean(status)}")

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def _failed(self, exc: Exception) -> None:
        self.errors += 1
        level = logging.WARNING if self.errors == 1 else logging.DEBUG
        logger.log(level, "systemd notify failed (%d so far): %s", self.errors, exc)


def _clean(text: str) -> str:
    return " ".join(text.split())[:MAX_STATUS_CHARS]


def _watchdog_timeout_s(env: Mapping[str, str]) -> float | None:
    usec = env.get("WATCHDOG_USEC", "")
    if not usec:
        return None
    pid = env.get("WATCHDOG_PID", "")
    try:
        if pid and int(pid) != os.getpid():
            return None
        value = int(usec)
    except ValueError:
        logger.warning("ignoring malformed WATCHDOG_USEC=%r / WATCHDOG_PID=%r", usec, pid)
        return None
    if value <= 0:
        return None
    return value / 1e6
