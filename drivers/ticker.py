"""A fixed-rate tick that no single stalled CPU can stop: one thread per CPU, first one wins.

Why: a simulated firmware stands in for a microcontroller, which never stops. Its Python
thread does: on a virtual machine whose host throttles one virtual CPU at a time (seen on
the shared 2-core machine beside two CPU hogs: one vCPU at a time stops for ~100 ms, about
once a second, while the other runs on), a sleeping thread's wake-up timer sits on the CPU
it slept on, so the firmware went quiet for 100 ms while the daemon's reader, on the other
CPU, listened on time: a real 100 ms silence, and a fault, caused by the simulator.

``SpreadTicker`` runs one waiting thread pinned to each CPU the process may use (at most
``max_threads``). The first wakes at the due time, each other one ``stagger_s`` after the
one before; whichever finds the tick not done runs it and moves the due time on, the
others find it done and wait for the next. So the tick is as late as the least-stalled
CPU plus a stagger. (Waking all at the same instant made them fight for the GIL and the
lock: 2.6 wakes per thread per tick, measured, against one with the stagger.)

It cannot help when the thread stalled on the frozen CPU holds the GIL (the process's
whole Python stops then) or is inside the tick (holding the lock): beside two hogs, 4 of
60 simulated runs still met such a silence, and the firmware's gap log
(drivers.kobuki.firmware_gaps) showed it was that case (README, "Under load and under
attack"). For that, the simulated firmware has a standby process (drivers.kobuki.standby).

Ownership: ``_next_s`` and ``_last_s`` belong to whichever ticker thread holds ``_lock``;
the callback runs under ``_lock``, so it never runs twice at once.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable

from drivers.threads import NamedThread

__all__ = ["SpreadTicker", "spread_cpus"]

logger = logging.getLogger(__name__)

Tick = Callable[[float, float], None]
"""``tick(now_s, dt_s)``: now on the monotonic clock, dt since the previous tick."""


def spread_cpus(max_threads: int) -> list[int | None]:
    """The CPUs to pin one thread each to (None: one unpinned thread, where pinning is not
    available or only one CPU is allowed)."""
    if max_threads < 1:
        raise ValueError("max_threads must be >= 1")
    getaff = getattr(os, "sched_getaffinity", None)
    cpus = sorted(getaff(0)) if getaff is not None else []
    if len(cpus) < 2 or max_threads == 1:
        return [None]
    return list(cpus[:max_threads])


class SpreadTicker:
    """Call ``tick(now_s, dt_s)`` every ``period_s`` from whichever of its threads wakes first.

    max_lag_s: behind schedule by more than this, skip ahead (one tick with the whole dt)
    instead of bursting the missed ticks. name: every thread's name (a CPU profile by
    thread name, ``qbotd bench``, adds them up). stagger_s: how much later than the one
    before each thread wakes (None: a quarter period, at most 2 ms).
    """

    def __init__(
        self,
        period_s: float,
        tick: Tick,
        *,
        name: str,
        max_lag_s: float,
        max_threads: int = 2,
        stagger_s: float | None = None,
    ) -> None:
        if not period_s > 0.0 or max_lag_s < 0.0:
            raise ValueError("period_s must be > 0 and max_lag_s >= 0")
        if stagger_s is None:
            stagger_s = min(0.002, 0.25 * period_s)
        if not 0.0 <= stagger_s < period_s:
            raise ValueError("stagger_s must be >= 0 and < period_s")
        self._stagger_s = stagger_s
        self._period_s = period_s
        self._tick = tick
        self._name = name
        self._max_lag_s = max_lag_s
        self._cpus = spread_cpus(max_threads)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._next_s = self._last_s = 0.0
        self.ticks = 0
        """Ticks run so far (written under the lock)."""

    def start(self) -> None:
        if self._threads:
            raise RuntimeError("ticker already started")
        self._next_s = self._last_s = time.monotonic()
        for i, cpu in enumerate(self._cpus):
            thread = NamedThread(target=self._run, args=(cpu, i * self._stagger_s),
                                 name=self._name, daemon=True)  # fmt: skip
            self._threads.append(thread)
            thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=timeout_s)

    def _run(self, cpu: int | None, offset_s: float) -> None:
        if cpu is not None:
            try:
                os.sched_setaffinity(0, {cpu})  # 0: this thread, on Linux
            except OSError as exc:
                logger.debug("%s: cannot pin to CPU %d: %s", self._name, cpu, exc)
        while True:
            with self._lock:
                due_s = self._next_s + offset_s
            if self._stop.wait(max(0.0, due_s - time.monotonic())):
                return
            with self._lock:
                now = time.monotonic()
                if now < self._next_s or self._stop.is_set():
                    continue  # another thread ran this tick
                if now - self._next_s > self._max_lag_s:
                    dt_s, self._next_s = now - self._last_s, now
                else:
                    dt_s = self._period_s
                self._next_s += self._period_s
                self._last_s = now
                self.ticks += 1
                self._tick(now, dt_s)
