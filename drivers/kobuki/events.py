"""Edge events from consecutive Kobuki feedback packets (bumpers, cliffs, power, ...)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Final

from drivers.kobuki.feedback import BasicSensors
from drivers.kobuki.protocol import (
    BATTERY_CRITICAL_V,
    BATTERY_DV_PER_V,
    BATTERY_LOW_V,
    Bumper,
    Buttons,
    Charger,
    Cliff,
    OverCurrent,
    WheelDrop,
)

__all__ = ["EventDetector", "EventKind", "KobukiEvent"]


class EventKind(StrEnum):
    BUMPER_PRESSED = "bumper_pressed"
    BUMPER_RELEASED = "bumper_released"
    CLIFF = "cliff"
    WHEEL_DROP = "wheel_drop"
    BUTTON = "button"
    CHARGER = "charger"
    BATTERY_LOW = "battery_low"
    BATTERY_CRITICAL = "battery_critical"
    OVERCURRENT = "overcurrent"
    ONLINE = "online"
    OFFLINE = "offline"


@dataclass(frozen=True, slots=True)
class KobukiEvent:
    """kind: an EventKind (a str); stamp_s: host monotonic time; detail: e.g. "left" or
    "centre detected"."""

    kind: str
    stamp_s: float
    detail: str = ""


_CHARGER_TEXT: Final = {
    Charger.DISCHARGING: "unplugged",
    Charger.DOCK_CHARGED: "dock charged",
    Charger.DOCK_CHARGING: "dock charging",
    Charger.ADAPTER_CHARGED: "adapter charged",
    Charger.ADAPTER_CHARGING: "adapter charging",
}


def _names(flag_type: type[Bumper | Cliff | WheelDrop | Buttons | OverCurrent], bits: int) -> list[
    tuple[str, bool]
]:
    return [(str(member.name).lower(), bool(bits & member.value)) for member in flag_type]


class EventDetector:
    """Compares each basic-sensor reading with the previous one; the first is compared with
    an all-clear state, so a bumper already pressed at start-up is reported."""

    def __init__(self) -> None:
        self._prev = BasicSensors(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 255, 0)

    def update(self, basic: BasicSensors, stamp_s: float) -> list[KobukiEvent]:
        prev, self._prev = self._prev, basic
        events: list[KobukiEvent] = []

        def edges(flag_type: type[Bumper | Cliff | WheelDrop | Buttons | OverCurrent],
                  old: int, new: int, on: tuple[str, str], off: tuple[str, str] | None) -> None:
            for (name, was), (_, now) in zip(
                _names(flag_type, old), _names(flag_type, new), strict=True
            ):
                if now and not was:
                    events.append(KobukiEvent(on[0], stamp_s, f"{name}{on[1]}"))
                elif was and not now and off is not None:
                    events.append(KobukiEvent(off[0], stamp_s, f"{name}{off[1]}"))

        edges(Bumper, prev.bumper, basic.bumper, (EventKind.BUMPER_PRESSED, ""),
              (EventKind.BUMPER_RELEASED, ""))
        edges(Cliff, prev.cliff, basic.cliff, (EventKind.CLIFF, " detected"),
              (EventKind.CLIFF, " cleared"))
        edges(WheelDrop, prev.wheel_drop, basic.wheel_drop, (EventKind.WHEEL_DROP, " dropped"),
              (EventKind.WHEEL_DROP, " raised"))
        edges(Buttons, prev.buttons, basic.buttons, (EventKind.BUTTON, " pressed"),
              (EventKind.BUTTON, " released"))
        edges(OverCurrent, prev.over_current, basic.over_current,
              (EventKind.OVERCURRENT, " tripped"), (EventKind.OVERCURRENT, " cleared"))
        if basic.charger != prev.charger:
            text = _CHARGER_TEXT.get(basic.charger, f"state {basic.charger}")  # type: ignore[call-overload]
            events.append(KobukiEvent(EventKind.CHARGER, stamp_s, text))
        old_v, new_v = prev.battery_dv / BATTERY_DV_PER_V, basic.battery_dv / BATTERY_DV_PER_V
        if new_v < BATTERY_CRITICAL_V <= old_v:
            events.append(KobukiEvent(EventKind.BATTERY_CRITICAL, stamp_s, f"{new_v:.1f} V"))
        elif new_v < BATTERY_LOW_V <= old_v:
            events.append(KobukiEvent(EventKind.BATTERY_LOW, stamp_s, f"{new_v:.1f} V"))
        return events
