"""The Kobuki driver's transmission thread: the port's only writer."""

from __future__ import annotations

import contextlib
import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from typing import Final

from drivers.kobuki.commands import BaseControl, Command, encode_packet
from drivers.kobuki.link import PortLink, WriteOutcome
from drivers.kobuki.scheduler import STOP, CommandScheduler
from drivers.kobuki.standstill import Standstill
from drivers.threads import NamedThread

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

    lock: the driver's lock; schedule, standstill and ``online()`` are read and updated
    with it held. A kick is rung on a bell the thread waits on without the lock, and the
    command path rings it after releasing the lock, so a woken transmitter does not queue
    up behind the caller for the lock. A write that fails marks ``broken`` (the reception
    thread then reopens the port); one that times out is counted by the link and logged
    now and then; either way the command is sent again on the next pass. Its last write
    is a stop.
    """

    def __init__(self, link: PortLink, lock: threading.Lock, schedule: CommandScheduler,
                 standstill: Standstill, online: Callable[[], bool]) -> None:
        self._link = link
        self._lock = lock
        self._bell: queue.SimpleQueue[bool] = queue.SimpleQueue()
        self._schedule = schedule
        self._standstill = standstill
        self._online = online
        self._fresh = False  # guarded by lock: send at once (the bell is or will be rung)
        self._closing = threading.Event()
        self.broken = False  # guarded by lock; cleared by the reception thread
        self.last_error: str | None = None  # guarded by lock
        self.wakes = 0  # passes of the loop; written by the transmission thread only
        self._thread = NamedThread(target=self._run, name="kobuki-tx", daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def kick(self) -> bool:
        """With the lock held: send now. True if the caller must ring() (best once it has
        released the lock); False if a kick is pending already."""
        if self._fresh:
            return False
        self._fresh = True
        return True

    def ring(self) -> None:
        """Wake the thread for a kick; any thread, with or without the lock."""
        self._bell.put(True)

    def stop(self, timeout_s: float) -> None:
        self._closing.set()
        self._bell.put(True)
        self._thread.join(timeout=timeout_s)

    def _run(self) -> None:
        retry_s = -math.inf  # no send before this (after a failed one)
        idle_pass = False  # the last pass sent nothing
        while not self._closing.is_set():
            with self._lock:
                timeout_s = 0.0 if self._fresh else self._timeout_s(retry_s, idle_pass)
            if timeout_s > 0.0:
                with contextlib.suppress(queue.Empty):
                    self._bell.get(timeout=timeout_s)
            with self._lock:
                if self._fresh:
                    self._fresh = False
                    self._drain_bell()
                self.wakes += 1
                idle = self._closing.is_set() or not self._link.connected
                commands = [] if idle else self._schedule.due(
                    time.monotonic(), online=self._online()
                )
            idle_pass = not commands
            if commands and not self._send(commands):
                retry_s = time.monotonic() + _RETRY_S
        self._send([STOP])  # the last word to the base is always zero

    def _timeout_s(self, retry_s: float, idle_pass: bool) -> float:
        """With the lock held: how long to wait for a kick before the next send is due."""
        now = time.monotonic()
        if self._link.connected:
            due_s = max(self._schedule.next_due_s(now, online=self._online()), retry_s)
            timeout_s = min(due_s - now, _MAX_WAIT_S)
        else:
            timeout_s = _MAX_WAIT_S  # the reception thread kicks once the port is open
        return max(timeout_s, _MIN_WAIT_S) if idle_pass else timeout_s

    def _drain_bell(self) -> None:
        """Drop rings of kicks this pass serves (at most a spurious pass is left)."""
        with contextlib.suppress(queue.Empty):
            while True:
                self._bell.get_nowait()

    def _send(self, commands: list[Command]) -> bool:
        """Write one packet per command, then account for what reached the port; whether
        the write went through."""
        outcome, why = self._link.write(b"".join(encode_packet(c) for c in commands))
        written_s = time.monotonic()
        base = next((c for c in commands if isinstance(c, BaseControl)), None)
        with self._lock:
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
