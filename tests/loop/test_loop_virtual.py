"""FixedRateLoop on a virtual clock: schedule, skip-not-burst, overrun streaks, stop, busy-wait."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from qbotd.runtime.loop import FixedRateLoop, LoopError, TickTiming, VirtualClock
from qbotd.runtime.loop_stats import LoopStats


class PreemptedClock(VirtualClock):
    """A virtual clock whose ``nth`` sleep returns ``extra_s`` late (process descheduled)."""

    def __init__(self, nth: int, extra_s: float) -> None:
        super().__init__()
        self.nth = nth
        self.extra_s = extra_s

    def sleep_until(self, deadline_s: float) -> None:
        super().sleep_until(deadline_s)
        if self.sleeps == self.nth:
            self.advance(self.extra_s)


class SpyClock(VirtualClock):
    """A virtual clock that remembers every deadline it was asked to sleep to."""

    def __init__(self, *, oversleep_s: float, read_cost_s: float) -> None:
        super().__init__(oversleep_s=oversleep_s, read_cost_s=read_cost_s)
        self.sleep_targets: list[float] = []

    def sleep_until(self, deadline_s: float) -> None:
        self.sleep_targets.append(deadline_s)
        super().sleep_until(deadline_s)


class Recorder:
    """A tick that records timings, spends ``work_s(seq)`` of virtual time and stops at ``n``."""

    def __init__(self, clock: VirtualClock, n: int, work_s: float = 0.0) -> None:
        self.clock = clock
        self.n = n
        self.work_s = work_s
        self.timings: list[TickTiming] = []
        self.work_by_seq: dict[int, float] = {}

    def __call__(self, timing: TickTiming) -> bool:
        self.timings.append(timing)
        self.clock.advance(self.work_by_seq.get(timing.seq, self.work_s))
        return timing.seq + 1 < self.n


def test_10000_ticks_keep_the_period_without_drift() -> None:
    clock = VirtualClock(1000.0, oversleep_s=80e-6)
    rec = Recorder(clock, 10_000, work_s=2e-3)
    stats = LoopStats(100.0)
    result = FixedRateLoop(100.0, rec, clock=clock, stats=stats).run()
    assert result.ticks == 10_000 and result.skipped == 0 and result.overruns == 0
    deadlines = np.array([t.deadline_s for t in rec.timings])
    ideal = 1000.0 + np.arange(10_000) * 0.01
    # Absolute deadlines: tick k is exactly start + k * period, no accumulated error.
    assert np.max(np.abs(deadlines - ideal)) < 1e-9
    lateness = np.array([t.lateness_s for t in rec.timings])
    assert np.allclose(lateness[1:], 80e-6)
    assert rec.timings[-1].woke_s - ideal[-1] == pytest.approx(80e-6)
    snap = stats.snapshot()
    assert snap.ticks == 10_000 and snap.drift_s == pytest.approx(80e-6)
    assert snap.rate_hz_measured == pytest.approx(100.0, rel=1e-5)
    assert snap.compute_p99_s == pytest.approx(2e-3)
    assert [t.seq for t in rec.timings] == list(range(10_000))
    assert all(t.compute_s == pytest.approx(2e-3) for t in rec.timings[1:])


def test_late_by_more_than_a_period_skips_keeps_phase_and_never_bursts() -> None:
    clock = VirtualClock()
    rec = Recorder(clock, 20, work_s=1e-3)
    rec.work_by_seq[5] = 0.035  # tick 5 at t=0.05 ends at 0.085: deadlines 0.06..0.08 missed
    result = FixedRateLoop(100.0, rec, clock=clock).run()
    deadlines = [round(t.deadline_s, 9) for t in rec.timings]
    assert deadlines[:6] == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    # The next tick takes the latest due deadline (0.08) late by 5 ms; 0.06 and 0.07 skipped.
    assert deadlines[6] == 0.08
    assert rec.timings[6].lateness_s == pytest.approx(0.005)
    assert rec.timings[6].skipped == 2
    assert deadlines[7:] == [round(0.09 + 0.01 * i, 9) for i in range(13)]
    # Never two ticks closer than a period after the overrun (no burst).
    woke = np.array([t.woke_s for t in rec.timings])
    assert np.min(np.diff(woke)) > 0.005 - 1e-9
    assert result.skipped == 2 and result.overruns == 1
    assert result.longest_overrun_streak == 1


def test_late_wake_from_preemption_is_skipped_too() -> None:
    clock = PreemptedClock(4, 0.0251)  # descheduled for 25 ms during the 4th sleep
    rec = Recorder(clock, 10)
    stats = LoopStats(100.0)
    result = FixedRateLoop(100.0, rec, clock=clock, stats=stats).run()
    # The statistics see the whole stall, the tick sees lateness against its own slot.
    assert stats.snapshot().lateness_max_s == pytest.approx(0.0251)
    t = rec.timings[3]
    assert round(t.deadline_s, 9) == 0.05 and t.lateness_s == pytest.approx(0.0051)
    assert t.skipped == 2 and result.skipped == 2
    assert result.overruns == 0


def test_overrun_streak_trips_once_after_n() -> None:
    clock = VirtualClock()
    rec = Recorder(clock, 40, work_s=0.015)  # 1.5 periods of work every tick
    calls: list[int] = []
    loop = FixedRateLoop(
        100.0, rec, clock=clock, overrun_streak_fault=5, on_overrun_streak=calls.append
    )
    result = loop.run()
    assert calls == [5]
    assert loop.streak_tripped and result.longest_overrun_streak == 40
    assert result.overruns == 40
    # Skip-not-burst: deadlines strictly increase and every tick wakes less than a period late.
    assert all(t.lateness_s < 0.01 for t in rec.timings)
    deadlines = [t.deadline_s for t in rec.timings]
    assert all(b > a for a, b in zip(deadlines, deadlines[1:], strict=False))


def test_streak_resets_after_an_on_time_tick() -> None:
    clock = VirtualClock()
    rec = Recorder(clock, 30, work_s=1e-3)
    for seq in (3, 5, 7, 9):
        rec.work_by_seq[seq] = 0.012
    calls: list[int] = []
    loop = FixedRateLoop(
        100.0, rec, clock=clock, overrun_streak_fault=2, on_overrun_streak=calls.append
    )
    result = loop.run()
    assert result.overruns == 4 and result.longest_overrun_streak == 1 and calls == []
    assert not loop.streak_tripped


def test_request_stop_from_another_thread_ends_run() -> None:
    clock = VirtualClock()
    loop: FixedRateLoop

    def tick(timing: TickTiming) -> bool:
        clock.advance(1e-4)
        if timing.seq == 123:
            t = threading.Thread(target=loop.request_stop)
            t.start()
            t.join()
        return timing.seq < 100_000

    loop = FixedRateLoop(100.0, tick, clock=clock)
    result = loop.run()
    assert result.ticks == 124 and result.stop_requested
    assert loop.stop_requested


def test_stop_requested_before_run_runs_no_tick() -> None:
    clock = VirtualClock()
    rec = Recorder(clock, 10)
    loop = FixedRateLoop(100.0, rec, clock=clock)
    loop.request_stop()
    assert loop.run().ticks == 0 and rec.timings == []


def test_busy_wait_tail_sleeps_early_then_spins_to_the_deadline() -> None:
    clock = SpyClock(oversleep_s=150e-6, read_cost_s=1e-6)
    rec = Recorder(clock, 1000, work_s=1e-3)
    FixedRateLoop(100.0, rec, clock=clock, busy_wait_s=500e-6).run()
    deadlines = np.array([t.deadline_s for t in rec.timings])
    assert np.allclose(np.array(clock.sleep_targets), deadlines - 500e-6)
    lateness = np.array([t.lateness_s for t in rec.timings])
    # The 150 us oversleep lands inside the 500 us tail: wake within a clock read of the deadline.
    assert np.all(lateness >= 0.0) and np.all(lateness <= 1.5e-6)


def test_busy_wait_shorter_than_the_oversleep_leaves_the_rest() -> None:
    clock = VirtualClock(oversleep_s=300e-6, read_cost_s=1e-7)
    rec = Recorder(clock, 100)
    FixedRateLoop(100.0, rec, clock=clock, busy_wait_s=100e-6).run()
    assert all(t.lateness_s == pytest.approx(200e-6, abs=1e-6) for t in rec.timings[1:])


@pytest.mark.parametrize("rate_hz", [0.0, -1.0, 1000.5, math.nan, math.inf])
def test_bad_rate_rejected(rate_hz: float) -> None:
    with pytest.raises(LoopError, match="rate_hz"):
        FixedRateLoop(rate_hz, lambda t: False)


def test_rate_bounds_accepted() -> None:
    assert FixedRateLoop(1000.0, lambda t: False).period_s == pytest.approx(1e-3)
    assert FixedRateLoop(0.5, lambda t: False).period_s == pytest.approx(2.0)


@pytest.mark.parametrize("busy_s", [-1e-3, 0.01, 0.02, math.nan])
def test_bad_busy_wait_rejected(busy_s: float) -> None:
    with pytest.raises(LoopError, match="busy_wait_s"):
        FixedRateLoop(100.0, lambda t: False, busy_wait_s=busy_s)


def test_bad_streak_and_mismatched_stats_rejected() -> None:
    with pytest.raises(LoopError, match="overrun_streak_fault"):
        FixedRateLoop(100.0, lambda t: False, overrun_streak_fault=0)
    with pytest.raises(LoopError, match="stats"):
        FixedRateLoop(100.0, lambda t: False, stats=LoopStats(500.0))


def test_tick_exception_propagates_and_loop_can_run_again() -> None:
    clock = VirtualClock()
    seen: list[tuple[int, float]] = []
    raised: list[int] = []

    def tick(timing: TickTiming) -> bool:
        seen.append((timing.seq, timing.deadline_s))
        if timing.seq == 3 and not raised:
            raised.append(timing.seq)
            raise RuntimeError("boom")
        return timing.seq < 4

    loop = FixedRateLoop(100.0, tick, clock=clock)
    with pytest.raises(RuntimeError, match="boom"):
        loop.run()
    assert [seq for seq, _ in seen] == [0, 1, 2, 3]
    clock.advance(1.0)  # some time passes before the second run
    restart_s = clock.now()
    seen.clear()
    result = loop.run()
    # The second run ticks again from seq 0 on a schedule that starts at its own start.
    assert result.ticks == 5 and not result.stop_requested
    assert [seq for seq, _ in seen] == [0, 1, 2, 3, 4]
    assert [d for _, d in seen] == pytest.approx([restart_s + k * 0.01 for k in range(5)])
