"""The run summary: settle time, errors after settling, path length, final error.

Samples are stored into preallocated arrays by the loop thread (no allocation per tick);
the summary is computed once, after the run.

Path length does not integrate measurement noise: summing every tick's displacement adds
each sample's noise (16.7 m for a 9.3 m path at 3 mm of mocap noise). The track is
decimated instead: a displacement counts once the pose is ``path_floor_m`` away from the
last counted point, and the partial step to the last sample is added at the end. The
endpoints' noise along the track cancels from one step to the next; what is left is the
across-track noise, a relative bias of about (sigma / floor)^2, and the chord's shortfall
on a curve of radius r, about floor^2 / (24 r^2). On the 27 s circle (r = 0.5 m) with the
default 0.1 m floor: -0.2 % without noise, within 0.2 % at 3 mm and 1 to 2 % at 10 mm.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_PATH_FLOOR_M", "HEADING_SETTLE_RAD", "POSITION_SETTLE_M", "RunLog", "RunSummary",
    "path_length_m", "settle_index", "summarise",
]  # fmt: skip

POSITION_SETTLE_M = 0.01
HEADING_SETTLE_RAD = 0.02
DEFAULT_PATH_FLOOR_M = 0.1  # the default of [run] path_floor_m


@dataclass(frozen=True)
class RunSummary:
    """What a run achieved (the summary ``qbotd sim`` prints; README.md).

    settle_time_s: earliest trajectory time after which the position error stays below
    1 cm and the heading error below 0.02 rad to the end of the run (None if never, and
    None for a run that did not finish: stopped or faulted; so is rms_position_error_m).
    path_length_m: the measured track's length, decimated at the noise floor (see above).
    """

    settle_time_s: float | None
    rms_position_error_m: float | None
    max_position_error_m: float
    path_length_m: float
    final_error: list[float]
    duration_s: float
    samples: int
    lateness_p50_s: float | None = None  # the run's wake-up lateness (qbotd.runtime.loop_stats);
    lateness_p99_s: float | None = None  # None where no real-time loop ran (simulate)
    lateness_max_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values."""
        return asdict(self)


class RunLog:
    """A run's samples: trajectory time, measured pose and error. ``capacity``: max samples."""

    def __init__(self, capacity: int) -> None:
        self._data = np.full((capacity, 7), np.nan)
        self._n = 0

    def clear(self) -> None:
        """Start a new run."""
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def append(
        self, t_s: float, pose: tuple[float, float, float], error: tuple[float, float, float]
    ) -> None:
        """Store one tick; samples past the capacity are dropped (the run is over by then)."""
        if self._n < len(self._data):
            row = self._data[self._n]
            row[0] = t_s
            row[1], row[2], row[3] = pose
            row[4], row[5], row[6] = error
            self._n += 1

    def summary(
        self, *, finished: bool = True, path_floor_m: float = DEFAULT_PATH_FLOOR_M
    ) -> RunSummary:
        """The summary of what was stored; ``finished``: the run completed its trajectory."""
        d = self._data[: self._n]
        if self._n == 0:
            return RunSummary(None, None, math.nan, 0.0, [math.nan] * 3, 0.0, 0)
        return summarise(
            d[:, 0], d[:, 1:3], d[:, 4:7], finished=finished, path_floor_m=path_floor_m
        )


def path_length_m(xy_m: np.ndarray, floor_m: float = DEFAULT_PATH_FLOOR_M) -> float:
    """Length of the track ``xy_m`` (N, 2; non-finite rows skipped), decimated at ``floor_m``."""
    valid = xy_m[np.isfinite(xy_m).all(axis=1)]
    if len(valid) < 2:
        return 0.0
    total = 0.0
    ax, ay = float(valid[0, 0]), float(valid[0, 1])
    for x, y in valid[1:].tolist():
        step = math.hypot(x - ax, y - ay)
        if step >= floor_m:
            total += step
            ax, ay = x, y
    x, y = valid[-1].tolist()
    return total + math.hypot(x - ax, y - ay)


def settle_index(position_error_m: np.ndarray, heading_error_rad: np.ndarray) -> int | None:
    """The first sample from which the position error stays below ``POSITION_SETTLE_M`` and
    the heading error below ``HEADING_SETTLE_RAD`` to the end (None: the last one is out)."""
    good = (position_error_m < POSITION_SETTLE_M) & (np.abs(heading_error_rad) < HEADING_SETTLE_RAD)
    bad = ~good
    if len(bad) == 0 or bad[-1]:
        return None
    return int(np.flatnonzero(bad)[-1]) + 1 if bad.any() else 0


def summarise(
    t_s: np.ndarray,
    xy_m: np.ndarray,
    error: np.ndarray,
    *,
    finished: bool = True,
    path_floor_m: float = DEFAULT_PATH_FLOOR_M,
) -> RunSummary:
    """Summary of a run given as arrays: times (N,), positions (N, 2), errors (N, 3)."""
    pos_err = np.hypot(error[:, 0], error[:, 1])
    first = settle_index(pos_err, error[:, 2])
    path = path_length_m(xy_m, path_floor_m)
    settle: float | None
    rms: float | None
    if first is None or not finished:
        settle, rms = None, None
    else:
        settle = float(t_s[first])
        rms = float(np.sqrt(np.mean(pos_err[first:] ** 2)))
    return RunSummary(
        settle_time_s=settle,
        rms_position_error_m=rms,
        max_position_error_m=float(np.nanmax(pos_err)),
        path_length_m=path,
        final_error=[float(v) for v in error[-1]],
        duration_s=float(t_s[-1]),
        samples=len(t_s),
    )
