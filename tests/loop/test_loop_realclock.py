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


def test_busy_wait_spin_lets_other_threads_run() -> None:
    """The spin releases the GIL: a thread woken during it runs at once, not after the 5 ms
    switch interval (a serial reader or a zenoh callback in the daemon)."""
    lags_s: list[float] = []
    stop = threading.Event()

    def partner() -> None:
        while not stop.is_set() and len(lags_s) < 10_000:
            t0 = time.monotonic()
            time.sleep(0.001)
            lags_s.append(time.monotonic() - t0 - 0.001)

    thread = threading.Thread(target=partner, daemon=True)
    thread.start()
    try:
        FixedRateLoop(100.0, lambda t: t.seq < 100, busy_wait_s=8e-3).run()
    finally:
        stop.set()
        thread.join(5)
    lags_s.sort()
    # Measured: about 950 wake-ups with p90 lag 65 us; a spin holding the GIL allows about
    # 250 (the partner only runs while the loop sleeps) with p90 near 8 ms.
    assert len(lags_s) > 500
    assert lags_s[int(len(lags_s) * 0.9)] < 4e-3
