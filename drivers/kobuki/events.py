"""Edge events from consecutive Kobuki feedback packets (bumpers, cliffs, power, ...)."""

from __future__ import annotations

from operator import itemgetter
from typing import Final

from drivers.hal import BaseEvent, BaseEventKind
from drivers.kobuki.feedback import BasicSensors
from drivers.kobuki.layout import basic_values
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


# The Kobuki's events are the abstraction's: its kinds are the values the outputs name.
EventKind = BaseEventKind
KobukiEvent = BaseEvent


_CHARGER_TEXT: Final = {
    Charger.DISCHARGING: "unplugged",
    Charger.DOCK_CHARGED: "dock charged",
    Charger.DOCK_CHARGING: "dock charging",
    Charger.ADAPTER_CHARGED: "adapter charged",
    Charger.ADAPTER_CHARGING: "adapter charging",
}


def _bits(flag_type: type[Bumper | Cliff | WheelDrop | Buttons | OverCurrent]) -> tuple[
    tuple[str, int], ...
]:
    return tuple((str(member.name).lower(), int(member.value)) for member in flag_type)


# Per bit field, in the order events are reported: its index in the BasicSensors field
# order, its bits (name, mask), and the (kind, suffix) of its rising and falling edges.
# Built once: iterating the enums on every packet cost more than the rest of the decode.
_EDGES: Final = (
    (1, _bits(Bumper), (EventKind.BUMPER_PRESSED, ""), (EventKind.BUMPER_RELEASED, "")),
    (3, _bits(Cliff), (EventKind.CLIFF, " detected"), (EventKind.CLIFF, " cleared")),
    (2, _bits(WheelDrop), (EventKind.WHEEL_DROP, " dropped"), (EventKind.WHEEL_DROP, " raised")),
    (8, _bits(Buttons), (EventKind.BUTTON, " pressed"), (EventKind.BUTTON, " released")),
    (11, _bits(OverCurrent), (EventKind.OVERCURRENT, " tripped"),
     (EventKind.OVERCURRENT, " cleared")),
)
_CHARGER, _BATTERY = 9, 10
# The fields events are derived from; a packet that repeats them has none.
_WATCHED: Final = itemgetter(1, 2, 3, 8, 9, 10, 11)


class EventDetector:
    """Compares each basic-sensor reading with the previous one; the first is compared with
    an all-clear state, so a bumper already pressed at start-up is reported."""

    def __init__(self) -> None:
        self._prev: tuple[int, ...] = basic_values(
            BasicSensors(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 255, 0)
        )
        self._prev_watched = _WATCHED(self._prev)

    def update(self, basic: BasicSensors, stamp_s: float) -> list[KobukiEvent]:
        return self.update_values(basic_values(basic), stamp_s)

    def update_values(self, basic: tuple[int, ...], stamp_s: float) -> list[KobukiEvent]:
        """As update(), from the BasicSensors values in field order."""
        watched = _WATCHED(basic)
        if watched == self._prev_watched:
            return []
        prev, self._prev, self._prev_watched = self._prev, basic, watched
        events: list[KobukiEvent] = []
        for index, bits, on, off in _EDGES:
            old, new = prev[index], basic[index]
            if old == new:
                continue
            for name, mask in bits:
                if new & mask and not old & mask:
                    events.append(KobukiEvent(on[0], stamp_s, f"{name}{on[1]}"))
                elif old & mask and not new & mask:
                    events.append(KobukiEvent(off[0], stamp_s, f"{name}{off[1]}"))
        charger = basic[_CHARGER]
        if charger != prev[_CHARGER]:
            text = _CHARGER_TEXT.get(charger, f"state {charger}")  # type: ignore[call-overload]
            events.append(KobukiEvent(EventKind.CHARGER, stamp_s, text))
        old_v, new_v = prev[_BATTERY] / BATTERY_DV_PER_V, basic[_BATTERY] / BATTERY_DV_PER_V
        if new_v < BATTERY_CRITICAL_V <= old_v:
            events.append(KobukiEvent(EventKind.BATTERY_CRITICAL, stamp_s, f"{new_v:.1f} V"))
        elif new_v < BATTERY_LOW_V <= old_v:
            events.append(KobukiEvent(EventKind.BATTERY_LOW, stamp_s, f"{new_v:.1f} V"))
        return events
