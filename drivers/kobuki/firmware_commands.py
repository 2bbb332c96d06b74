"""What the simulated Kobuki firmware does with the host's commands.

Base control drives the wheels with the firmware's semantics (outer wheel thresholded at
0.7 m/s, 0.230 m decode geometry), after an optional dead time, and an optional watchdog
stops them when base control stops arriving. Version, UDID and gain requests are answered
in the next feedback packet; the gain can be set; the GP output is kept. Over-current cuts
the motors off until it clears.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Final

from drivers.kobuki.commands import (
    BaseControl,
    Command,
    GetControllerGain,
    GpOutput,
    RequestExtra,
    SetControllerGain,
)
from drivers.kobuki.convert import wheel_speeds_from_speed_radius
from drivers.kobuki.feedback_types import ControllerInfo, Udid, Version
from drivers.kobuki.protocol import ExtraFlag
from drivers.plant import DiffDrivePlant

__all__ = [
    "DEFAULT_FIRMWARE_VERSION",
    "DEFAULT_HARDWARE_VERSION",
    "DEFAULT_UDID",
    "HostCommands",
    "ReceivedCommand",
]

logger = logging.getLogger(__name__)

# A typical base (the versions kobuki-version-info shows in the official docs).
DEFAULT_HARDWARE_VERSION: Final = Version(1, 0, 4)
DEFAULT_FIRMWARE_VERSION: Final = Version(1, 2, 0)
DEFAULT_UDID: Final = Udid(97713968, 842422349, 1361404194)
_STOP: Final = BaseControl(0, 0)


@dataclass(frozen=True, slots=True)
class ReceivedCommand:
    """A command the firmware decoded, with the host monotonic time it was read."""

    stamp_s: float
    command: Command


class HostCommands:
    """The firmware's state of the host's commands, and the wheels they drive.

    Owned by ``KobukiFirmware``: every call is made under its lock (on its thread, or on a
    test's thread through its methods). latency_s, watchdog_s, wheel_base_m,
    max_wheel_speed_mps: as ``KobukiFirmware``'s command_latency_s, firmware_watchdog_s,
    wheel_base_m and max_wheel_speed_mps. now_s: the monotonic time the watchdog starts at.
    """

    def __init__(  # noqa: PLR0913
        self,
        plant: DiffDrivePlant,
        *,
        latency_s: float,
        watchdog_s: float | None,
        wheel_base_m: float,
        max_wheel_speed_mps: float,
        versions: tuple[Version, Version, Udid],
        now_s: float,
    ) -> None:
        self._plant = plant
        self._latency_s = latency_s
        self._watchdog_s = watchdog_s
        self._wheel_base_m = wheel_base_m
        self._max_wheel_mps = max_wheel_speed_mps
        self._versions = versions
        self.received: deque[ReceivedCommand] = deque(maxlen=100_000)
        self.active = _STOP  # the base control driving the wheels
        self.gain = ControllerInfo(0, 100000, 100, 2000)
        self.gp_out = 0
        self._pending: deque[tuple[float, BaseControl]] = deque()
        self._last_base_s = now_s
        self._reply_flags = 0  # ExtraFlag bits asked for since the last packet
        self._reply_gain = False
        self._cut_off = False

    def take(self, commands: Iterable[Command], now_s: float) -> None:
        """Execute the commands of one read of the host, then what is due by ``now_s``."""
        base: BaseControl | None = None
        for cmd in commands:
            self.received.append(ReceivedCommand(now_s, cmd))
            if isinstance(cmd, BaseControl):
                base = cmd  # read at the same instant: the last one wins at once
            else:
                self._execute(cmd, now_s)
        if base is not None:
            self._execute(base, now_s)
        while self._pending and self._pending[0][0] <= now_s:
            self._drive(self._pending.popleft()[1])
        expired = self._watchdog_s is not None and now_s - self._last_base_s > self._watchdog_s
        if expired and self.active != _STOP and not self._pending:
            logger.info("firmware watchdog: no base control for %s s", self._watchdog_s)
            self._drive(_STOP)

    def cut_off(self, over_current: bool) -> None:
        """Over-current stops the motors; once it clears they follow the active command."""
        self._cut_off = over_current
        if over_current:
            self._plant.command_wheels(0.0, 0.0)
        else:
            self._drive(self.active)

    def take_replies(self) -> dict[str, object]:
        """The replies the host asked for since the last packet (usually none), by the
        ``FeedbackPacket`` field each goes in."""
        flags, self._reply_flags = self._reply_flags, 0
        gain, self._reply_gain = self._reply_gain, False
        if not (flags or gain):
            return {}
        hardware, firmware, udid = self._versions
        return {
            "hardware_version": hardware if flags & ExtraFlag.HARDWARE_VERSION else None,
            "firmware_version": firmware if flags & ExtraFlag.FIRMWARE_VERSION else None,
            "udid": udid if flags & ExtraFlag.UDID else None,
            "controller_info": self.gain if gain else None,
        }

    def _execute(self, cmd: Command, now_s: float) -> None:
        match cmd:
            case BaseControl():
                self._last_base_s = now_s
                if self._latency_s > 0.0:
                    self._pending.append((now_s + self._latency_s, cmd))
                else:
                    self._drive(cmd)
            case RequestExtra(flags):
                self._reply_flags |= int(flags)
            case GetControllerGain():
                self._reply_gain = True
            case SetControllerGain(gain_type, kp, ki, kd):
                self.gain = ControllerInfo(gain_type, kp, ki, kd)
                self._reply_gain = True
            case GpOutput(bits):
                self.gp_out = bits
            case _:
                logger.debug("firmware ignores %r", cmd)

    def _drive(self, cmd: BaseControl) -> None:
        self.active = cmd
        if self._cut_off:
            return
        left, right = wheel_speeds_from_speed_radius(
            cmd.speed_mmps,
            cmd.radius_mm,
            wheel_base_m=self._wheel_base_m,
            max_wheel_speed_mps=self._max_wheel_mps,
        )
        self._plant.command_wheels(left, right)
