"""FixedRateLoop on the real monotonic clock: a short sanity run with generous bounds."""

from __future__ import annotations

import signal
import threading
import time

from qbotd.loop import FixedRateLoop, TickTiming
from qbotd.loopstats import LoopStats


def test_one_second_at_200_hz_keeps_the_schedule() -> None:
    stats = LoopStats(200.0)

    def tick(timing: TickTiming) -> bool:
        return timing.seq + 1 + timing.skipped < 200

    t0 = time.monotonic()
    result = FixedRateLoop(200.0, tick, stats=stats).run()
    wall_s = time.monotonic() - t0
    snap = stats.snapshot()
    # The 200th slot is at 0.995 s whatever the jitter; a shared 2-core machine may skip some.
    assert 0.95 < wall_s < 1.5
    assert result.ticks + result.skipped == 200
    assert result.skipped < 20
    assert snap.lateness_p50_s < 2e-3 and abs(snap.drift_s) < 5e-3 * (1 + result.skipped)


def test_busy_wait_on_the_real_clock_wakes_at_or_after_the_deadline() -> None:
    late: list[float] = []

    def tick(timing: TickTiming) -> bool:
        late.append(timing.lateness_s)
        return timing.seq < 50

    FixedRateLoop(100.0, tick, busy_wait_s=1e-3).run()
    assert min(late) >= 0.0
    assert sorted(late)[len(late) // 2] < 2e-3


def test_request_stop_from_a_signal_handler_ends_within_a_period() -> None:
    loop: FixedRateLoop
    stopped_at: list[float] = []

    def handler(signum: int, frame: object) -> None:
        stopped_at.append(time.monotonic())
        loop.request_stop()

    loop = FixedRateLoop(100.0, lambda t: t.seq < 1000)
    previous = signal.signal(signal.SIGUSR1, handler)
    timer = threading.Timer(0.2, signal.raise_signal, (signal.SIGUSR1,))
    try:
        timer.start()
        result = loop.run()
        end = time.monotonic()
    finally:
        timer.cancel()
        signal.signal(signal.SIGUSR1, previous)
    assert result.stop_requested and 5 < result.ticks < 1000
    assert stopped_at and end - stopped_at[0] < 0.25
