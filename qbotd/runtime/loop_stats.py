"""Running loop statistics: wake lateness and compute time over a preallocated ring buffer.

``record`` is O(1) and allocates nothing (two stores into fixed ``array('d')`` buffers and a
few counters), so it can run on every tick. Percentiles are computed only by
``snapshot()``, off the hot path, over the last ``window_s`` of ticks; maxima, counts and
drift cover the whole run.

One definition of lateness, reported the same everywhere (the run summary, the status,
each tick's ``lateness_s`` in the recording and the zenoh state samples): how late a tick
woke after the deadline the loop slept for, before any skipping (a 25 ms stall at 100 Hz
is 25 ms, and its skipped deadlines are counted apart). Its percentiles are nearest-rank
(:func:`quantile`: the smallest sample not exceeded by q of the samples, numpy's
``inverted_cdf``), so a p99 is always a lateness some tick really had.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass
from typing import Final

import numpy as np

__all__ = ["DEFAULT_WINDOW_S", "QUANTILE_METHOD", "LoopStats", "LoopStatsSnapshot", "quantile"]

DEFAULT_WINDOW_S: Final = 60.0
QUANTILE_METHOD: Final = "inverted_cdf"


def quantile(samples: np.ndarray, percent: float) -> float:
    """The nearest-rank ``percent`` percentile of ``samples`` (NaN when there are none)."""
    if len(samples) == 0:
        return math.nan
    return float(np.percentile(samples, percent, method=QUANTILE_METHOD))


@dataclass(frozen=True, slots=True)
class LoopStatsSnapshot:
    """Loop statistics at one moment.

    rate_hz_target: the configured rate.
    rate_hz_measured: ticks per second between the first and the last wake-up (NaN < 2 ticks).
    ticks: ticks recorded since ``start``; window_ticks: how many the percentiles cover.
    lateness_*_s: wake-up lateness after the deadline (p50/p99 over the window, max over the run).
    compute_*_s: tick work time, same windows.
    overruns: ticks whose work ended after the next deadline; skipped: deadlines dropped.
    elapsed_s: last wake-up minus first wake-up.
    drift_s: how late the last wake-up is against the ideal schedule that starts at the
        first deadline and spans ``ticks - 1 + skipped`` periods; for an absolute schedule it
        is just the last tick's lateness, for a loop that sleeps a period after its work it
        grows without bound.
    """

    rate_hz_target: float
    rate_hz_measured: float
    ticks: int
    window_ticks: int
    lateness_p50_s: float
    lateness_p99_s: float
    lateness_max_s: float
    compute_p50_s: float
    compute_p99_s: float
    compute_max_s: float
    overruns: int
    skipped: int
    elapsed_s: float
    drift_s: float


class LoopStats:
    """Ring buffers of the last ``window_s`` of ticks at ``rate_hz`` (at least 16 samples).

    Not thread-safe by design: the loop thread records; take snapshots on the same thread,
    or accept that a snapshot from another thread may mix two consecutive ticks.
    """

    def __init__(self, rate_hz: float, *, window_s: float = DEFAULT_WINDOW_S) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz must be positive, got {rate_hz!r}")
        if not (math.isfinite(window_s) and window_s > 0.0):
            raise ValueError(f"window_s must be positive, got {window_s!r}")
        self.rate_hz: Final = float(rate_hz)
        self.capacity: Final = max(16, math.ceil(window_s * rate_hz))
        self._lateness = array("d", bytes(8 * self.capacity))
        self._compute = array("d", bytes(8 * self.capacity))
        self._period_s = 1.0 / rate_hz
        self.reset()

    def reset(self) -> None:
        """Forget everything recorded (the loop calls this when a run starts)."""
        self._i: int = 0
        self._n = 0
        self._first_woke_s = math.nan
        self._first_deadline_s = math.nan
        self._last_woke_s = math.nan
        self._lateness_max_s = 0.0
        self._compute_max_s = 0.0
        self._skipped = 0
        self._overruns = 0

    def record(
        self, lateness_s: float, compute_s: float, woke_s: float, skipped: int, overruns: int
    ) -> None:
        """Record one tick (``skipped`` and ``overruns`` are the loop's running totals)."""
        i = self._i
        self._lateness[i] = lateness_s
        self._compute[i] = compute_s
        i += 1
        self._i = 0 if i == self.capacity else i
        if self._n == 0:
            self._first_woke_s = woke_s
            self._first_deadline_s = woke_s - lateness_s
        self._n += 1
        self._last_woke_s = woke_s
        if lateness_s > self._lateness_max_s:
            self._lateness_max_s = lateness_s
        if compute_s > self._compute_max_s:
            self._compute_max_s = compute_s
        self._skipped = skipped
        self._overruns = overruns

    @property
    def ticks(self) -> int:
        return self._n

    def lateness_window(self) -> np.ndarray:
        """A copy of the lateness samples in the window (oldest first)."""
        return self._ordered(self._lateness)

    def compute_window(self) -> np.ndarray:
        """A copy of the compute-time samples in the window (oldest first)."""
        return self._ordered(self._compute)

    def _ordered(self, buf: array[float]) -> np.ndarray:
        data = np.frombuffer(buf, dtype=np.float64)
        if self._n < self.capacity:
            return data[: self._n].copy()
        return np.concatenate((data[self._i :], data[: self._i]))

    def snapshot(self) -> LoopStatsSnapshot:
        """Compute the percentiles (O(window log window); call off the hot path)."""
        n = self._n
        window = min(n, self.capacity)
        if window:
            lat = np.frombuffer(self._lateness, dtype=np.float64)[:window]
            comp = np.frombuffer(self._compute, dtype=np.float64)[:window]
            lat50, lat99 = quantile(lat, 50.0), quantile(lat, 99.0)
            comp50, comp99 = quantile(comp, 50.0), quantile(comp, 99.0)
        else:
            lat50 = lat99 = comp50 = comp99 = math.nan
        elapsed_s = self._last_woke_s - self._first_woke_s if n else math.nan
        slots = n - 1 + self._skipped
        rate = (n - 1) / elapsed_s if n >= 2 and elapsed_s > 0.0 else math.nan
        return LoopStatsSnapshot(
            rate_hz_target=self.rate_hz,
            rate_hz_measured=rate,
            ticks=n,
            window_ticks=window,
            lateness_p50_s=lat50,
            lateness_p99_s=lat99,
            lateness_max_s=self._lateness_max_s if n else math.nan,
            compute_p50_s=comp50,
            compute_p99_s=comp99,
            compute_max_s=self._compute_max_s if n else math.nan,
            overruns=self._overruns,
            skipped=self._skipped,
            elapsed_s=elapsed_s,
            drift_s=(
                self._last_woke_s - self._first_deadline_s - slots * self._period_s
                if n
                else math.nan
            ),
        )
