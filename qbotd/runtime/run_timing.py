"""A run's wake-up lateness: the per-tick value every output sees, and the run's percentiles.

The loop's ``TickTiming.lateness_s`` is measured against the latest due deadline (after
skipping), while :class:`qbotd.runtime.loop_stats.LoopStats` records it against the deadline the
loop slept for. :func:`tick_lateness_s` turns the first into the second, so each tick's
``lateness_s`` (recording, zenoh state) is the value the statistics hold.

:class:`RunTiming` is a daemon output: it keeps the ``lateness_s`` of the run's ticks, the
ones recorded in mode starting or running (exactly those a run's recording holds: from the
``starting`` event to the event that ends the run), and gives the run's percentiles with
:func:`qbotd.runtime.loop_stats.quantile`. The loop thread owns it: it records and summarises there.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from qbotd.control.modes import ACTIVE_MODES, Mode
from qbotd.runtime.loop_stats import quantile
from qbotd.runtime.records import Event, TickRecord
from qbotd.runtime.summary import RunSummary

__all__ = ["RunLateness", "RunTiming", "tick_lateness_s"]

_ACTIVE = frozenset(m.value for m in ACTIVE_MODES)


def tick_lateness_s(
    lateness_s: float, skipped_now: int, skipped_before: int, period_s: float
) -> float:
    """The lateness against the slept-for deadline, given the loop's ``lateness_s`` against
    the latest due one and how many deadlines it skipped for this tick."""
    return lateness_s + (skipped_now - skipped_before) * period_s


@dataclass(frozen=True, slots=True)
class RunLateness:
    """The run's wake-up lateness (s): nearest-rank p50 and p99, and the maximum, over
    ``ticks`` ticks."""

    lateness_p50_s: float
    lateness_p99_s: float
    lateness_max_s: float
    ticks: int


class RunTiming:
    """Collects the run's per-tick lateness into a buffer that grows by doubling (no
    allocation on an ordinary tick)."""

    def __init__(self, capacity: int = 4096) -> None:
        self._data = np.empty(max(16, capacity))
        self._n = 0

    def record_event(self, ev: Event) -> None:
        """A run starts: forget the last one."""
        if ev.kind == Mode.STARTING.value:
            self._n = 0

    def record_tick(self, rec: TickRecord) -> None:
        """Keep the lateness of a tick of the run."""
        if rec.mode in _ACTIVE:
            if self._n == len(self._data):
                self._data = np.concatenate((self._data, np.empty(len(self._data))))
            self._data[self._n] = rec.lateness_s
            self._n += 1

    def lateness(self) -> RunLateness:
        """The run's figures so far (NaN before its first tick)."""
        samples = self._data[: self._n]
        top = float(samples.max()) if self._n else math.nan
        return RunLateness(quantile(samples, 50.0), quantile(samples, 99.0), top, self._n)

    def summarised(self, summary: RunSummary) -> RunSummary:
        """``summary`` with the run's lateness figures (None where there were no ticks)."""
        late = self.lateness()
        return dataclasses.replace(
            summary,
            lateness_p50_s=_finite(late.lateness_p50_s),
            lateness_p99_s=_finite(late.lateness_p99_s),
            lateness_max_s=_finite(late.lateness_max_s),
        )


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None
