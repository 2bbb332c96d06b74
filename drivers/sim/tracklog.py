"""What the world simulator writes for the job that ran it: the true track and the
firmware's command pickups, each as raw little-endian float64 (``numpy.fromfile``).

Both stamps are ``time.monotonic()``, which every process on the machine shares, so the job
can put them beside its own ticks. The truth file holds rows ``(stamp_s, x_m, y_m,
theta_rad)``, one per mocap frame read (the stream's rate), theta continuous; the pickup
file rows ``(stamp_s, speed_mmps, radius_mm)``, one per firmware read that took a base
control (the link's command pickup), with the command that took effect.
"""

from __future__ import annotations

import logging
import os
import sys
from array import array
from collections.abc import Iterable, Sequence
from pathlib import Path

from drivers.hal import Pose2D
from drivers.kobuki.convert import speed_radius_from_velocity

__all__ = ["MAX_ROWS", "TrackLog", "as_picked_up", "write_floats"]

logger = logging.getLogger(__name__)

MAX_ROWS = 1_000_000  # 2.3 h at 120 Hz, 32 MB: past it, recording stops (and says so once)


def as_picked_up(commands: Iterable[Sequence[float]]) -> list[tuple[float, float]]:
    """Commands (v_mps, omega_radps) as the world's base takes them, the pickup file's row
    units: (speed mm/s, radius mm), converted exactly as the Kobuki driver converts them."""
    return [speed_radius_from_velocity(v, w) for v, w in commands]


class TrackLog:
    """True poses with their monotonic stamps, kept in memory until :meth:`write`.

    One owner: the Motive server's thread appends; the main thread writes after that
    thread is joined (WorldSim.stop).
    """

    def __init__(self, max_rows: int = MAX_ROWS) -> None:
        self._data = array("d")
        self._rows = 0
        self._max_rows = max_rows

    def __len__(self) -> int:
        return self._rows

    def append(self, stamp_s: float, pose: Pose2D) -> None:
        """Add one row (ignored past ``max_rows``)."""
        if self._rows >= self._max_rows:
            if self._rows == self._max_rows:
                logger.warning("truth log full at %d rows: later poses are not kept", self._rows)
                self._rows += 1
            return
        self._data.extend((stamp_s, pose.x_m, pose.y_m, pose.theta_rad))
        self._rows += 1

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write the rows to ``path`` (complete or not at all: written aside, then renamed)."""
        write_floats(path, self._data)


def write_floats(path: str | os.PathLike[str], values: Iterable[float]) -> None:
    """Raw little-endian float64 values to ``path``, atomically."""
    data = values if isinstance(values, array) else array("d", values)
    if sys.byteorder != "little":  # pragma: no cover - every machine we run on is
        data = array("d", data)
        data.byteswap()
    target = Path(path)
    part = target.with_name(target.name + ".part")
    with open(part, "wb") as f:
        data.tofile(f)
    os.replace(part, target)
