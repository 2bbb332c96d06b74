"""The line command language that injects faults and world events into a KobukiFirmware."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Final

from drivers.kobuki.firmware import KobukiFirmware
from drivers.kobuki.protocol import Bumper, Buttons, Cliff, OverCurrent, WheelDrop

__all__ = ["COMMAND_HELP", "ControlError", "apply_line"]

COMMAND_HELP: Final = """\
stdin commands (one per line; '#' starts a comment; answers go to stderr, 'status' to stdout):
  garbage N                 write N random bytes before the next packet
  corrupt N                 corrupt the checksum of the next N packets
  false_header N            precede each of the next N packets with AA 55 and a random length
  inner_header N            put AA 55 inside the payload of the next N packets
  split N                   write each of the next N packets in two parts (partial reads)
  silence S                 send no feedback for S seconds
  unplug S                  close the pty and remove the link; re-create both after S seconds
  bumper press|release [left|centre|right|all]     (default centre)
  cliff on|off [left|centre|right|all]             (default centre)
  wheel_drop on|off [left|right|both]              (default both)
  button press|release B0|B1|B2
  overcurrent on|off [left|right|both]             (default both; on cuts the motors)
  battery VOLTS             battery voltage, e.g. 13.9
  charger CODE              0 discharging, 2/6 dock charged/charging, 18/22 adapter
  status                    print one JSON line: timestamp, pose, active command, counters
"""


class ControlError(ValueError):
    """A control line that cannot be applied."""


_SIDES: Final[dict[str, dict[str, int]]] = {
    "bumper": {"left": Bumper.LEFT, "centre": Bumper.CENTRE, "center": Bumper.CENTRE,
               "right": Bumper.RIGHT, "all": 7},
    "cliff": {"left": Cliff.LEFT, "centre": Cliff.CENTRE, "center": Cliff.CENTRE,
              "right": Cliff.RIGHT, "all": 7},
    "wheel_drop": {"left": WheelDrop.LEFT, "right": WheelDrop.RIGHT, "both": 3},
    "over_current": {"left": OverCurrent.LEFT, "right": OverCurrent.RIGHT, "both": 3},
    "buttons": {"b0": Buttons.B0, "b1": Buttons.B1, "b2": Buttons.B2},
}
_DEFAULT_SIDE: Final = {"bumper": "centre", "cliff": "centre", "wheel_drop": "both",
                        "over_current": "both"}
_ON: Final = {"press": True, "on": True, "release": False, "off": False}


def _count(args: list[str]) -> int:
    if len(args) != 1 or not args[0].isdigit():
        raise ControlError("expected one non-negative integer")
    return int(args[0])


def _seconds(args: list[str]) -> float:
    try:
        value = float(args[0]) if len(args) == 1 else math.nan
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 <= value <= 3600.0):
        raise ControlError("expected one duration in seconds (0..3600)")
    return value


def _switch(fw: KobukiFirmware, field: str, args: list[str]) -> None:
    if not 1 <= len(args) <= 2 or args[0] not in _ON:
        raise ControlError(f"expected on/off (press/release) and an optional side for {field}")
    default = _DEFAULT_SIDE.get(field)
    side = (args[1] if len(args) == 2 else default or "").lower()
    mask = _SIDES[field].get(side)
    if mask is None:
        raise ControlError(f"unknown side {side!r} for {field}; one of {sorted(_SIDES[field])}")
    current = int(getattr(fw.sensors(), field))
    fw.set_sensors(**{field: current | mask if _ON[args[0]] else current & ~mask})


def _battery(fw: KobukiFirmware, args: list[str]) -> None:
    try:
        volts = float(args[0]) if len(args) == 1 else math.nan
    except ValueError:
        volts = math.nan
    if not 0.0 <= volts <= 25.5:
        raise ControlError("expected a battery voltage in 0..25.5")
    fw.set_sensors(battery_v=volts)


def _charger(fw: KobukiFirmware, args: list[str]) -> None:
    if len(args) != 1 or args[0] not in {"0", "2", "6", "18", "22"}:
        raise ControlError("expected a charger code: 0, 2, 6, 18 or 22")
    fw.set_sensors(charger=int(args[0]))


def status_json(fw: KobukiFirmware) -> str:
    state = fw.plant.state()
    active = fw.active_command()
    stats = fw.parser_stats()
    return json.dumps({
        "timestamp_ms": fw.timestamp_ms,
        "device": fw.device_path,
        "pose": [state.pose.x_m, state.pose.y_m, state.pose.theta_rad],
        "wheels_mps": [state.left_mps, state.right_mps],
        "speed_mmps": active.speed_mmps,
        "radius_mm": active.radius_mm,
        "packets_sent": fw.packets_sent,
        "commands_received": len(fw.received()),
        "host_packets": stats.packets,
        "host_dropped": stats.dropped,
    })


_ACTIONS: Final[dict[str, Callable[[KobukiFirmware, list[str]], None]]] = {
    "garbage": lambda fw, a: fw.inject_garbage(_count(a)),
    "corrupt": lambda fw, a: fw.corrupt_checksums(_count(a)),
    "false_header": lambda fw, a: fw.inject_false_headers(_count(a)),
    "inner_header": lambda fw, a: fw.inject_inner_headers(_count(a)),
    "split": lambda fw, a: fw.split_writes(_count(a)),
    "silence": lambda fw, a: fw.silence(_seconds(a)),
    "unplug": lambda fw, a: fw.unplug(_seconds(a)),
    "bumper": lambda fw, a: _switch(fw, "bumper", a),
    "cliff": lambda fw, a: _switch(fw, "cliff", a),
    "wheel_drop": lambda fw, a: _switch(fw, "wheel_drop", a),
    "button": lambda fw, a: _switch(fw, "buttons", a[:1] + [s.lower() for s in a[1:]]),
    "overcurrent": lambda fw, a: _switch(fw, "over_current", a),
    "battery": _battery,
    "charger": _charger,
}


def apply_line(fw: KobukiFirmware, line: str) -> str | None:
    """Apply one control line; returns text for stdout (``status``) or None.

    Raises ControlError with a readable message for anything malformed.
    """
    words = line.split("#", 1)[0].split()
    if not words:
        return None
    verb, args = words[0].lower(), words[1:]
    if verb == "status":
        return status_json(fw)
    action = _ACTIONS.get(verb)
    if action is None:
        raise ControlError(f"unknown command {verb!r}; try --help")
    action(fw, [a.lower() for a in args])
    return None
