"""The Kobuki driver's transmission thread: the port's only writer."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from drivers.kobuki.commands import BaseControl, Command, encode_packet
from drivers.kobuki.link import PortLink, WriteOutcome
from drivers.kobuki.scheduler import STOP, CommandScheduler
from drivers.kobuki.standstill import Standstill

__all__ = ["Transmitter"]

logger = logging.getLogger(__name__)


class Transmitter:
    """Sends what the scheduler says is due, at once when kicked, else every 20 ms.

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
        while not self._closing.is_set():
            with self._wake:
                if not self._fresh:
                    self._wake.wait(timeout=0.02)
                self._fresh = False
                idle = self._closing.is_set() or not self._link.connected
                commands = [] if idle else self._schedule.due(
                    time.monotonic(), online=self._online()
                )
            if commands:
                self._send(commands)
        self._send([STOP])  # the last word to the base is always zero

    def _send(self, commands: list[Command]) -> None:
        """Write one packet per command, then account for what reached the port."""
        outcome, why = self._link.write(b"".join(encode_packet(c) for c in commands))
        written_s = time.monotonic()
        base = next((c for c in commands if isinstance(c, BaseControl)), None)
        with self._wake:
            if outcome is not WriteOutcome.OK:
                self._schedule.resend()  # maybe not delivered: send again on the next pass
            if outcome is WriteOutcome.BROKEN:
                self.broken, self.last_error = True, why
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
