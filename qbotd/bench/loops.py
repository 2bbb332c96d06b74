"""The loop variants ``python -m qbotd.bench`` compares, each run with the same tick work.

``run_naive``: work, then ``time.sleep(period)``. ``run_absolute``: qbotd's
``FixedRateLoop`` on absolute deadlines, optionally with a busy-wait tail. Each returns a
``BenchResult``: wake lateness, tick compute time, garbage-collector pauses and drift (the
ticks an ideal clock would have run in the same wall time against those achieved, and how
late the last tick started against its ideal time). Progress goes to stderr.
"""

from __future__ import annotations

import gc
import math
import sys
import time
from dataclasses import dataclass
from typing import Final

from qbotd.bench.work import Work
from qbotd.runtime.loop import FixedRateLoop, TickTiming
from qbotd.runtime.loop_stats import LoopStats
from qbotd.runtime.notify import Notifier

__all__ = ["BenchResult", "run_absolute", "run_naive"]


PROGRESS_EVERY_S: Final = 10.0


@dataclass(frozen=True, slots=True)
class BenchResult:
    """One loop variant at one rate (all times in seconds)."""

    variant: str
    rate_hz: float
    seconds: float
    busy_wait_s: float
    ticks: int
    ideal_ticks: int
    skipped: int
    overruns: int
    rate_hz_measured: float
    lateness_p50_s: float
    lateness_p99_s: float
    lateness_max_s: float
    compute_p50_s: float
    compute_p99_s: float
    compute_max_s: float
    end_error_s: float
    gc_pauses: int
    gc_pause_max_s: float


class _GcWatch:
    """Counts collector pauses and keeps the longest (through ``gc.callbacks``)."""

    def __init__(self) -> None:
        self.count = 0
        self.max_s = 0.0
        self._t0 = 0.0

    def __call__(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
        else:
            pause_s = time.perf_counter() - self._t0
            self.count += 1
            self.max_s = max(self.max_s, pause_s)

    def __enter__(self) -> _GcWatch:
        gc.callbacks.append(self)
        return self

    def __exit__(self, *exc: object) -> None:
        gc.callbacks.remove(self)


def _progress(label: str, elapsed_s: float, seconds: float) -> None:
    print(f"  {label}: {elapsed_s:5.0f} / {seconds:.0f} s", file=sys.stderr, flush=True)


def run_naive(rate_hz: float, seconds: float, work: Work) -> BenchResult:
    """Work, then ``time.sleep(period)``: the loop most first versions are."""
    period_s = 1.0 / rate_hz
    stats = LoopStats(rate_hz, window_s=seconds + 1.0)
    label = f"naive {rate_hz:g} Hz"
    with _GcWatch() as gcw:
        start_s = time.monotonic()
        end_at_s = start_s + seconds
        next_report_s = start_s + PROGRESS_EVERY_S
        t0 = start_s
        oversleep_s = 0.0
        while t0 < end_at_s:
            work(t0 - start_s)
            t1 = time.monotonic()
            time.sleep(period_s)
            woke_s = time.monotonic()
            stats.record(oversleep_s, t1 - t0, t0, 0, 0)
            oversleep_s = woke_s - (t1 + period_s)
            t0 = woke_s
            if t0 >= next_report_s:
                _progress(label, t0 - start_s, seconds)
                next_report_s += PROGRESS_EVERY_S
    return _result("naive", seconds, 0.0, stats, gcw)


def run_absolute(rate_hz: float, seconds: float, work: Work, *, busy_wait_s: float) -> BenchResult:
    """qbotd's FixedRateLoop with the same work, a LoopStats and a (no-op) watchdog kick."""
    stats = LoopStats(rate_hz, window_s=seconds + 1.0)
    notifier = Notifier.from_env({})
    n_slots = max(1, math.floor(seconds * rate_hz))
    variant = "busy-wait" if busy_wait_s > 0.0 else "absolute"
    label = f"{variant} {rate_hz:g} Hz"
    every = max(1, round(PROGRESS_EVERY_S * rate_hz))
    period_s = 1.0 / rate_hz

    def tick(timing: TickTiming) -> bool:
        slot = timing.seq + timing.skipped
        work(slot * period_s)
        notifier.kick(timing.woke_s)
        if timing.seq % every == 0 and timing.seq:
            _progress(label, slot * period_s, seconds)
        return slot + 1 < n_slots

    loop = FixedRateLoop(rate_hz, tick, busy_wait_s=busy_wait_s, stats=stats)
    with _GcWatch() as gcw:
        loop.run()
    return _result(variant, seconds, busy_wait_s, stats, gcw)


def _result(
    variant: str, seconds: float, busy_wait_s: float, stats: LoopStats, gcw: _GcWatch
) -> BenchResult:
    snap = stats.snapshot()
    return BenchResult(
        variant, stats.rate_hz, seconds, busy_wait_s, snap.ticks,
        max(1, math.floor(seconds * stats.rate_hz)), snap.skipped, snap.overruns,
        snap.rate_hz_measured, snap.lateness_p50_s, snap.lateness_p99_s, snap.lateness_max_s,
        snap.compute_p50_s, snap.compute_p99_s, snap.compute_max_s, snap.drift_s,
        gcw.count, gcw.max_s,
    )  # fmt: skip
