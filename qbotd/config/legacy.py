"""The old driver keys, mapped to ``[drivers]``'s URLs before the config is built.

``pose_source`` and ``drive_sink`` (the old names, ``drivers.registry.OLD_DRIVER_NAMES``)
become ``[drivers] pose`` and ``base``; the sections they read (``[kobuki] port``, ``[natnet]
server``, ...) are still the drivers' options. ``[kobuki] odometry_start_pose`` becomes the
``start`` of ``odometry:`` with the old ``pose_source = "odometry"``, and is refused with
its replacement named otherwise. Giving an old key and its new one is refused.
"""

from __future__ import annotations

import math
from typing import Any, Final

from drivers.registry import OLD_DRIVER_NAMES
from qbotd.config.errors import require

__all__ = ["OLD_KEYS", "map_old_keys", "old_driver_url"]

# old top-level key -> the [drivers] key that replaces it
OLD_KEYS: Final = {"drive_sink": "base", "pose_source": "pose"}
# the old start pose of the odometry pose source: (section, key)
_OLD_START: Final = ("kobuki", "odometry_start_pose")


def old_driver_url(key: str, name: object) -> str:
    """The URL an old driver name means (ConfigError naming the new key if none)."""
    url = OLD_DRIVER_NAMES.get(name) if isinstance(name, str) else None
    new = f"drivers.{OLD_KEYS[key]}"
    require(url is not None, key,
            f"must be one of {', '.join(OLD_DRIVER_NAMES)}, got {name!r} (an old key: "
            f"{new} takes any driver URL)")  # fmt: skip
    assert url is not None
    return url


def map_old_keys(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with the old keys turned into ``[drivers]`` URLs (a copy; ``data`` is kept)."""
    data = dict(data)
    drivers = data.get("drivers", {})
    require(isinstance(drivers, dict), "drivers", f"must be a table, got {drivers!r}")
    drivers = dict(drivers)
    for old, new in OLD_KEYS.items():
        if old in data:
            require(new not in drivers, old,
                    f"give drivers.{new} only ({old} is its old name)")  # fmt: skip
            drivers[new] = old_driver_url(old, data.pop(old))
    section, key = _OLD_START
    table = data.get(section)
    if isinstance(table, dict) and key in table:
        table = dict(table)
        start = table.pop(key)
        data[section] = table
        full = f"{section}.{key}"
        require(drivers.get("pose") == OLD_DRIVER_NAMES["odometry"], full,
                'replaced by drivers.pose = "odometry:?start=X,Y,THETA" (m, m, rad)')  # fmt: skip
        ok = isinstance(start, list) and len(start) == 3 and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in start
        )
        require(ok, full, f"must be 3 finite numbers X, Y, THETA, got {start!r}")
        drivers["pose"] = "odometry:?start=" + ",".join(repr(float(v)) for v in start)
    if drivers:
        data["drivers"] = drivers
    return data
