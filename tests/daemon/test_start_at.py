"""The timed start's clock conversion, on an injected wall-minus-monotonic offset."""

from __future__ import annotations

from qbotd.config import RunSection
from qbotd.runtime.start_at import TimedStart, iso_wall

OFFSET_S = 1_800_000_000.0  # wall clock = monotonic + this


def test_instant_converted_once_and_trajectory_time_zero_at_it() -> None:
    timed = TimedStart(RunSection(max_start_delay_s=5.0), offset=lambda: OFFSET_S)
    now_s = 100.0
    assert "in the past" in (timed.arm(OFFSET_S + 99.9, now_s) or "")
    assert "run.max_start_delay_s (5 s)" in (timed.arm(OFFSET_S + 105.5, now_s) or "")
    assert timed.due(now_s + 10.0) is None  # neither refusal armed it
    assert timed.arm(OFFSET_S + 101.0, now_s) is None and timed.pending
    assert timed.due(100.999) is None
    assert timed.due(101.004) == 101.0  # the instant, not the tick
    assert timed.due(101.014) is None  # once
    detail = timed.begin(1, 101.0, 101.004, "unused")
    assert detail == f"timed start at {iso_wall(OFFSET_S + 101.0)}, first tick 4.0 ms after"
    info = timed.info
    assert info is not None and info.at_wall_s == OFFSET_S + 101.0
    assert (
        info.t0_wall_s == OFFSET_S + 101.0
        and abs(info.started_wall_s - info.t0_wall_s - 0.004) < 1e-6
    )
    assert timed.begin(2, 200.0, 200.0, "base moving after 0.30 s") == "base moving after 0.30 s"
    assert timed.info is not None and timed.info.at_wall_s is None  # the next one is untimed


def test_cancel_forgets_the_instant_and_stops_are_stamped() -> None:
    timed = TimedStart(RunSection(), offset=lambda: OFFSET_S)
    assert timed.arm(OFFSET_S + 10.0, 9.0) is None
    timed.cancel()
    assert not timed.pending and timed.due(11.0) is None and timed.at_wall_s is None
    timed.stopped(12.5)
    assert timed.last_stop_wall_s == OFFSET_S + 12.5
