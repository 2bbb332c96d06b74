"""The spread ticker: one tick per period, from threads pinned to different CPUs, never two
at once, skipping ahead after a stall; and the simulated Kobuki firmware ticks through it."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from drivers.kobuki.firmware import KobukiFirmware
from drivers.plant import DiffDrivePlant
from drivers.ticker import SpreadTicker, spread_cpus

MULTI_CPU = len(os.sched_getaffinity(0)) >= 2


def pinned_cpus(thread_name: str) -> list[str]:
    """The allowed-CPU lists of this process's OS threads called ``thread_name``."""
    out = []
    for task in Path("/proc/self/task").iterdir():
        try:
            name = (task / "comm").read_text().strip()
            status = (task / "status").read_text()
        except OSError:
            continue
        if name == thread_name:
            line = next(x for x in status.splitlines() if x.startswith("Cpus_allowed_list"))
            out.append(line.split(":", 1)[1].strip())
    return sorted(out)


def eventually(check: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    """Poll ``check`` every 10 ms until it holds or ``timeout_s`` passes (a busy machine
    may start a thread late)."""
    deadline = time.monotonic() + timeout_s
    while not check():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def test_spread_cpus_names_distinct_allowed_cpus() -> None:
    allowed = os.sched_getaffinity(0)
    cpus = spread_cpus(2)
    assert spread_cpus(1) == [None]
    if len(allowed) < 2:
        assert cpus == [None]
    else:
        assert len(cpus) == 2 and len(set(cpus)) == 2 and set(cpus) <= allowed
    with pytest.raises(ValueError):
        spread_cpus(0)


@pytest.mark.skipif(not MULTI_CPU, reason="needs two CPUs")
def test_one_tick_per_period_never_two_at_once_from_threads_on_two_cpus() -> None:
    inside = threading.Lock()
    overlaps = 0
    dts: list[float] = []
    threads: set[str] = set()

    def tick(_now_s: float, dt_s: float) -> None:
        nonlocal overlaps
        if not inside.acquire(blocking=False):
            overlaps += 1
            return
        dts.append(dt_s)
        threads.add(str(threading.get_ident()))
        time.sleep(0.001)
        inside.release()

    ticker = SpreadTicker(0.02, tick, name="test-ticker", max_lag_s=0.2)
    ticker.start()
    try:
        wanted = sorted(str(c) for c in spread_cpus(2))
        assert eventually(lambda: pinned_cpus("test-ticker") == wanted), pinned_cpus("test-ticker")
        before = len(dts)
        time.sleep(0.5)
        window = len(dts) - before
    finally:
        ticker.stop()
    assert overlaps == 0
    # 0.5 s at 50 Hz is 25 ticks; a busy machine delays some, two threads never double them.
    assert 10 <= window <= 27, window
    assert ticker.ticks == len(dts)
    assert all(dt == pytest.approx(0.02) or dt > 0.2 for dt in dts)  # a period, or a skip
    assert not any(t.name == "test-ticker" and t.is_alive() for t in threading.enumerate())


def test_a_stalled_tick_skips_ahead_instead_of_bursting() -> None:
    dts: list[float] = []

    def tick(_now_s: float, dt_s: float) -> None:
        dts.append(dt_s)
        if len(dts) == 2:
            time.sleep(0.3)  # the tick itself stalls, far past max_lag_s

    ticker = SpreadTicker(0.02, tick, name="test-stall", max_lag_s=0.1)
    ticker.start()
    try:
        deadline = time.monotonic() + 5.0
        while len(dts) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        ticker.stop()
    assert len(dts) >= 4
    assert dts[2] > 0.25  # one tick carrying the whole stall, not 15 ticks in a burst
    assert all(dt == pytest.approx(0.02) or dt > 0.1 for dt in dts[3:])  # a period, or a skip


@pytest.mark.skipif(not MULTI_CPU, reason="needs two CPUs")
def test_the_simulated_firmware_ticks_from_one_thread_per_cpu(tmp_path: Path) -> None:
    with KobukiFirmware(DiffDrivePlant(), link_path=tmp_path / "kobuki") as firmware:
        wanted = sorted(str(c) for c in spread_cpus(2))
        assert eventually(lambda: pinned_cpus("kobuki-firmware") == wanted)
        assert eventually(lambda: firmware.packets_sent >= 3)
    assert not any(t.name == "kobuki-firmware" and t.is_alive() for t in threading.enumerate())
    # A joined Python thread's OS thread may linger a moment in /proc before it exits.
    assert eventually(lambda: pinned_cpus("kobuki-firmware") == []), pinned_cpus("kobuki-firmware")


def voluntary_switches(thread_name: str) -> int:
    """The voluntary context switches (a wait, a lock or the GIL blocked) of this process's
    OS threads called ``thread_name``, summed."""
    total = 0
    for task in Path("/proc/self/task").iterdir():
        try:
            if (task / "comm").read_text().strip() != thread_name:
                continue
            status = (task / "status").read_text()
        except OSError:
            continue
        line = next(x for x in status.splitlines() if x.startswith("voluntary_ctxt_switches"))
        total += int(line.split(":", 1)[1])
    return total


@pytest.mark.timing
@pytest.mark.skipif(not MULTI_CPU, reason="needs two CPUs")
def test_the_threads_wake_staggered_not_fighting_for_the_lock() -> None:
    """Two threads woken at the same instant blocked on each other (GIL, lock): 3.0 wakes
    a tick between them with a 0.5 ms tick, measured (5.2 in the firmware); staggered,
    each wakes once a tick (2.0)."""
    def tick(_now_s: float, _dt_s: float) -> None:
        sum(range(20000))  # about 0.5 ms, as the firmware's tick

    ticker = SpreadTicker(0.02, tick, name="test-stagger", max_lag_s=0.2)
    ticker.start()
    try:
        assert eventually(lambda: ticker.ticks >= 3)
        ticks0, switches0 = ticker.ticks, voluntary_switches("test-stagger")
        time.sleep(1.0)
        ticks, switches = ticker.ticks - ticks0, voluntary_switches("test-stagger") - switches0
    finally:
        ticker.stop()
    assert ticks >= 20
    assert switches <= 2.6 * ticks, (switches, ticks)  # two threads, one wake each, and slack


def test_the_stagger_must_fit_in_a_period() -> None:
    with pytest.raises(ValueError):
        SpreadTicker(0.02, lambda _now, _dt: None, name="x", max_lag_s=0.1, stagger_s=0.02)
