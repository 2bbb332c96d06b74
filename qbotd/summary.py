"""The run summary: settle time, errors after settling, path length, final error.

Samples are stored into preallocated arrays by the loop thread (no allocation per tick);
the summary is computed once, after the run.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["POSITION_SETTLE_M", "HEADING_SETTLE_RAD", "RunLog", "RunSummary"]

POSITION_SETTLE_M = 0.01
HEADING_SETTLE_RAD = 0.02


@dataclass(frozen=True)
class RunSummary:
    """What a run achieved (DESIGN section 3.4).

    settle_time_s: earliest trajectory time after which the position error stays below
    1 cm and the heading error below 0.02 rad to the end of the run (None if never).
    """

    settle_time_s: float | None
    rms_position_error_m: float | None
    max_position_error_m: float
    path_length_m: float
    final_error: list[float]
    duration_s: float
    samples: int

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

    def summary(self) -> RunSummary:
        """The summary of what was stored."""
        d = self._data[: self._n]
        if self._n == 0:
            return RunSummary(None, None, math.nan, 0.0, [math.nan] * 3, 0.0, 0)
        return summarise(d[:, 0], d[:, 1:3], d[:, 4:7])


def summarise(t_s: np.ndarray, xy_m: np.ndarray, error: np.ndarray) -> RunSummary:
    """Summary of a run given as arrays: times (N,), positions (N, 2), errors (N, 3)."""
    pos_err = np.hypot(error[:, 0], error[:, 1])
    bad = ~((pos_err < POSITION_SETTLE_M) & (np.abs(error[:, 2]) < HEADING_SETTLE_RAD))
    valid_xy = xy_m[np.isfinite(xy_m).all(axis=1)]
    path = float(np.hypot(*np.diff(valid_xy, axis=0).T).sum()) if len(valid_xy) > 1 else 0.0
    settle: float | None
    rms: float | None
    if bad[-1]:
        settle, rms = None, None
    else:
        first = int(np.flatnonzero(bad)[-1]) + 1 if bad.any() else 0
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
