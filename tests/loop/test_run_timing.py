"""One lateness everywhere: the per-tick value the outputs get equals what LoopStats holds,
stalls included, and a run's percentiles cover exactly the ticks of the run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qbotd.runtime.loop import FixedRateLoop, TickTiming, VirtualClock
from qbotd.runtime.loop_stats import LoopStats, quantile
from qbotd.runtime.records import Event, TickRecord
from qbotd.runtime.run_timing import RunTiming, tick_lateness_s
from qbotd.runtime.summary import RunSummary


def test_per_tick_lateness_equals_the_loop_statistics_through_stalls() -> None:
    clock = VirtualClock(oversleep_s=0.0002)
    stats = LoopStats(100.0)
    seen: list[float] = []
    skipped_before = [0]

    def tick(timing: TickTiming) -> bool:
        seen.append(tick_lateness_s(timing.lateness_s, timing.skipped, skipped_before[0], 0.01))
        skipped_before[0] = timing.skipped
        clock.advance(0.001)
        if timing.seq in (5, 40):
            clock.advance(0.030)  # a stall: the next wake-up is 21.2 ms late, skips two
        return timing.seq < 99

    result = FixedRateLoop(100.0, tick, clock=clock, stats=stats).run()
    assert result.skipped == 4
    window = stats.lateness_window()
    assert len(seen) == len(window) == 100
    assert np.allclose(seen, window, rtol=0.0, atol=1e-12)
    assert max(seen) == pytest.approx(0.0212, abs=1e-9)  # the stall shows in full
    assert quantile(np.array(seen), 99.0) == pytest.approx(stats.snapshot().lateness_p99_s)


def tick(seq: int, mode: str, lateness_s: float) -> TickRecord:
    nan3 = (math.nan, math.nan, math.nan)
    return TickRecord(seq, 0.0, 0.0, nan3, nan3, nan3, (0.0, 0.0), mode, (0.0,) * 6,
                      math.nan, lateness_s, 0.0)  # fmt: skip


def test_run_timing_covers_the_run_only() -> None:
    timing = RunTiming(capacity=16)  # grows past its first buffer
    timing.record_tick(tick(0, "idle", 0.5))  # before the run: not counted
    timing.record_event(Event("starting", 0.0, "run 1"))
    lateness = [0.001 * (i % 7) for i in range(50)]
    for i, late in enumerate(lateness):
        timing.record_tick(tick(i + 1, "starting" if i < 3 else "running", late))
    timing.record_event(Event("finished", 0.0, "done"))
    timing.record_tick(tick(60, "finished", 0.9))  # the tick that ended it: not the run's
    figures = timing.lateness()
    assert figures.ticks == 50 and figures.lateness_max_s == max(lateness)
    assert figures.lateness_p99_s == float(np.percentile(lateness, 99, method="inverted_cdf"))
    summary = RunSummary(None, None, 0.0, 0.0, [0.0] * 3, 1.0, 50)
    assert timing.summarised(summary).lateness_p50_s == quantile(np.array(lateness), 50.0)
    timing.record_event(Event("starting", 0.0, "run 2"))
    assert timing.lateness().ticks == 0 and timing.summarised(summary).lateness_p99_s is None
