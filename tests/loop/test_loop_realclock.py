"""FixedRateLoop on the real monotonic clock: a short sanity run with generous bounds."""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path

import pytest

from qbotd.config import Config, load_config
from qbotd.runtime.loop import FixedRateLoop, MonotonicClock, TickTiming
from qbotd.runtime.loop_stats import LoopStats

pytestmark = [pytest.mark.timing, pytest.mark.alone]

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


class CountingClock(MonotonicClock):
    """The real clock, counting busy-wait iterations."""

    __slots__ = ("spins",)

    def __init__(self) -> None:
        self.spins = 0

    def relax(self) -> None:
        self.spins += 1
        super().relax()


@pytest.mark.parametrize("source", ["defaults", "qbotd.toml", "hil.toml", "sim.toml"])
def test_the_default_loop_does_not_spin(source: str) -> None:
    """No core is reserved for the loop by default, and there a busy-wait tail made runs
    under load worse (132 to 343 skipped ticks against 28 to 30 without it): the defaults
    and the shipped configs sleep to every deadline. A real second at the default uses a
    small fraction of a core (measured 0.7 to 0.8 % of the wall time on an idle 2-core
    machine; 2 % with the old 0.5 ms tail); the bound is 10 %."""
    cfg = Config() if source == "defaults" else load_config(DEPLOY / source)
    assert cfg.daemon.busy_wait_s == 0.0
    clock = CountingClock()
    loop = FixedRateLoop(
        cfg.daemon.rate_hz, lambda t: t.seq < 99, clock=clock, busy_wait_s=cfg.daemon.busy_wait_s
    )
    cpu0_s, wall0_s = time.thread_time(), time.monotonic()
    result = loop.run()
    cpu_s, wall_s = time.thread_time() - cpu0_s, time.monotonic() - wall0_s
    assert result.ticks + result.skipped >= 99
    assert clock.spins == 0
    assert cpu_s < 0.1 * wall_s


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
