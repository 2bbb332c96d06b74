"""The Kobuki driver's transmission thread: the port's only writer."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Final

from drivers.kobuki.commands import BaseControl, Command, encode_packet
from drivers.kobuki.link import PortLink, WriteOutcome
from drivers.kobuki.scheduler import STOP, CommandScheduler
from drivers.kobuki.standstill import Standstill

__all__ = ["Transmitter"]

logger = logging.getLogger(__name__)

# After a write that failed or timed out, the next try waits this long (as the old 20 ms
# pass did); no wait is longer than _MAX_WAIT_S (a kick ends it early anyway).
_RETRY_S: Final = 0.02
_MAX_WAIT_S: Final = 0.1
# A pass that sent nothing though a send seemed due (rounding at a deadline) waits this.
_MIN_WAIT_S: Final = 0.001


class Transmitter:
    """Sends what the scheduler says is due: at once when kicked (a changed command, a
    new link, a base come online), else when the next send falls due (a re-send, a
    request, the watchdog's stop), so a steady command costs a wake per re-send period,
    not one per command() call.

    wake: the driver's condition; schedule, standstill and ``online()`` are read and
    updated with it held. A write that fails marks ``broken`` (the reception thread then
    reopens the port); one that times out is counted by the link and logged now and then;
    either way the command is sent again on the next pass. Its last write is a stop.
    """

    def __init__(self, link: PortLink, wake: threading.Condition, schedule: CommandScheduler,
                 standstill: Standstill, online: Callable[[], bool]) -> None:
        self._link = link
        self._wake = wake
        self._schedule = schedule
        self._standstill = standstill
        self._online = online
        self._fresh = False  # guarded by wake
        self._closing = threading.Event()
        self.broken = False  # guarded by wake; cleared by the reception thread
        self.last_error: str | None = None  # guarded by wake
        self.wakes = 0  # passes of the loop; written by the transmission thread only
        self._thread = threading.Thread(target=self._run, name="kobuki-tx", daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def kick(self) -> None:
        """Send now; call with ``wake`` held."""
        self._fresh = True
        self._wake.notify()

    def stop(self, timeout_s: float) -> None:
        with self._wake:
            self._closing.set()
            self._wake.notify()
        self._thread.join(timeout=timeout_s)

    def _run(self) -> None:
        retry_s = -math.inf  # no send before this (after a failed one)
        idle_pass = False  # the last pass sent nothing
        while not self._closing.is_set():
            with self._wake:
                if not self._fresh:
                    self._wait(retry_s, idle_pass)
                self._fresh = False
                self.wakes += 1
                idle = self._closing.is_set() or not self._link.connected
                commands = [] if idle else self._schedule.due(
                    time.monotonic(), online=self._online()
                )
            idle_pass = not commands
            if commands and not self._send(commands):
                retry_s = time.monotonic() + _RETRY_S
        self._send([STOP])  # the last word to the base is always zero

    def _wait(self, retry_s: float, idle_pass: bool) -> None:
        """With ``wake`` held: wait until the next send is due or a kick."""
        now = time.monotonic()
        if self._link.connected:
            due_s = max(self._schedule.next_due_s(now, online=self._online()), retry_s)
            timeout_s = min(due_s - now, _MAX_WAIT_S)
        else:
            timeout_s = _MAX_WAIT_S  # the reception thread kicks once the port is open
        if idle_pass:
            timeout_s = max(timeout_s, _MIN_WAIT_S)
        if timeout_s > 0.0:
            self._wake.wait(timeout=timeout_s)

    def _send(self, commands: list[Command]) -> bool:
        """Write one packet per command, then account for what reached the port; whether
        the write went through."""
        outcome, why = self._link.write(b"".join(encode_packet(c) for c in commands))
        written_s = time.monotonic()
        base = next((c for c in commands if isinstance(c, BaseControl)), None)
        with self._wake:
            if outcome is not WriteOutcome.OK:
                self._schedule.resend()  # maybe not delivered: send again on the next pass
            if outcome is WriteOutcome.BROKEN:
                self.broken, self.last_error = True, why
                self._link.interrupt()  # the reader reopens the port
            elif outcome is WriteOutcome.OK and base is not None:
                if base == STOP:
                    self._standstill.arm(written_s)
                else:
                    self._standstill.disarm()
        if outcome is WriteOutcome.BROKEN:
            logger.warning("%s", why)
        elif outcome is WriteOutcome.TIMEOUT:
            # The other end is not reading (a starved simulator, a full buffer): not a
            # lost link.
            count = self._link.write_timeouts
            if count == 1 or count % 100 == 0:
                logger.warning("%s (%d so far)", why, count)
        return outcome is WriteOutcome.OK
