"""What the driver sends when: the command watchdog, re-sends and request reminders (no I/O)."""

from __future__ import annotations

import logging
import math

from drivers.kobuki.commands import BaseControl, Command, GetControllerGain, RequestExtra
from drivers.kobuki.protocol import ExtraFlag

__all__ = ["STOP", "CommandScheduler"]

logger = logging.getLogger(__name__)

STOP = BaseControl(0, 0)
_VERSION_FLAGS = ExtraFlag.HARDWARE_VERSION | ExtraFlag.FIRMWARE_VERSION | ExtraFlag.UDID
# wanted() keeps a command of age exactly watchdog_s; the stop is due just after.
_WATCHDOG_PAST_S = 1e-4


class CommandScheduler:
    """Decides which commands are due at a given time; the caller serialises access.

    watchdog_s: a command older than this is replaced by a stop.
    resend_period_s: the wanted command is re-sent this often (the firmware latches it, so
    a lost packet costs at most one period).
    request_period_s: versions/UDID and the controller gain are requested this often
    until answered (the official driver asks on every packet).
    """

    def __init__(self, *, watchdog_s: float, resend_period_s: float,
                 request_period_s: float) -> None:
        self._watchdog_s = watchdog_s
        self._resend_period_s = resend_period_s
        self._request_period_s = request_period_s
        self._command = STOP
        self._command_s = -math.inf
        self._sent: BaseControl | None = None
        self._sent_s = -math.inf
        self._requested_s = -math.inf
        self.need_versions = True
        self.need_gain = True

    def set_command(self, command: BaseControl, now: float) -> bool:
        """Take the wanted command; True if it differs from the one last sent (so it must
        go out now), False if it only refreshes the watchdog."""
        self._command, self._command_s = command, now
        return command != self._sent

    def on_connect(self) -> None:
        """A (possibly different) base: send the command again, ask for versions again."""
        self._sent = None
        self._requested_s = -math.inf
        self.need_versions = self.need_gain = True

    def resend(self) -> None:
        """The last command may not have arrived: send it again when next asked."""
        self._sent = None

    def wanted(self, now: float) -> BaseControl:
        return self._command if now - self._command_s <= self._watchdog_s else STOP

    def next_due_s(self, now: float, *, online: bool) -> float:
        """When due() will next have something to send, if nothing changes meanwhile (a
        changed command is signalled by set_command; a base coming online by the driver)."""
        wanted = self.wanted(now)
        next_s = math.inf
        if online or wanted == STOP:
            next_s = now if wanted != self._sent else self._sent_s + self._resend_period_s
        if self._command != STOP and wanted != STOP:
            # the watchdog's stop: due just after the command's age passes watchdog_s
            next_s = min(next_s, self._command_s + self._watchdog_s + _WATCHDOG_PAST_S)
        if online and (self.need_versions or self.need_gain):
            next_s = min(next_s, self._requested_s + self._request_period_s)
        return next_s

    def due(self, now: float, *, online: bool) -> list[Command]:
        """Commands to send now, one per packet. Before the base is online, only stops go
        out (like the official driver, which stays quiet until the base is alive)."""
        wanted = self.wanted(now)
        out: list[Command] = []
        if (wanted != self._sent or now >= self._sent_s + self._resend_period_s) and (
            online or wanted == STOP
        ):
            if wanted == STOP and self._command != STOP and self._sent not in (None, STOP):
                logger.info("command watchdog: no command for %.2f s, stopping", self._watchdog_s)
            out.append(wanted)
            self._sent, self._sent_s = wanted, now
        if online and now >= self._requested_s + self._request_period_s:
            if self.need_versions:
                out.append(RequestExtra(_VERSION_FLAGS))
            if self.need_gain:
                out.append(GetControllerGain())
            self._requested_s = now
        return out
