"""A fixed-rate loop on absolute monotonic deadlines: skip-not-burst, optional busy-wait tail
and warm-up.

Deadline k is ``start + k * period`` (computed, never accumulated from "now"), so the
schedule cannot drift. A tick that wakes a whole period or more late has missed
deadlines: they are skipped (counted, never run back to back) and the tick takes the
latest deadline already due, so the phase is kept. A tick whose work ends after the next
deadline is an overrun; ``overrun_streak_fault`` consecutive overruns trip the streak
flag and call ``on_overrun_streak`` once, which the daemon turns into a fault.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final, Protocol

from qbotd.runtime.loop_stats import LoopStats

__all__ = ["DEFAULT_RATE_HZ", "MAX_RATE_HZ", "Clock", "FixedRateLoop", "LoopError",
           "LoopResult", "MonotonicClock", "TickTiming", "VirtualClock"]  # fmt: skip

DEFAULT_RATE_HZ: Final = 100.0
MAX_RATE_HZ: Final = 1000.0
DEFAULT_OVERRUN_STREAK_FAULT: Final = 10
# The warm-up runs only if it wakes at least this long before the deadline (a late wake
# runs the tick at once instead). Why warm at all: on the shared 2-core VM eight small
# calls cost 320 us on their first pass after a 10 ms sleep, 29 us when run 0.3 ms after
# a pass of the same calls (README, "Performance").
_WARM_MARGIN_S = 0.0002


class LoopError(ValueError):
    """The loop was configured with an invalid rate, busy-wait tail or streak length."""


class Clock(Protocol):
    """A monotonic time source the loop sleeps against (seconds)."""

    def now(self) -> float: ...

    def sleep_until(self, deadline_s: float) -> None:
        """Return at or after ``deadline_s`` (at once if it has passed)."""

    def relax(self) -> None:
        """Called on every busy-wait iteration (let other threads run; may do nothing)."""


class MonotonicClock:
    """The real clock: ``time.monotonic`` (CLOCK_MONOTONIC), slept on with ``time.sleep``.

    Since Python 3.11 ``time.sleep`` is ``clock_nanosleep`` on CLOCK_MONOTONIC against an
    absolute deadline, resumed after signals (PEP 475), so the only error is the kernel's
    wake-up latency and timer slack.
    """

    __slots__ = ()

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline_s: float) -> None:
        remaining_s = deadline_s - time.monotonic()
        if remaining_s > 0.0:
            time.sleep(remaining_s)

    def relax(self) -> None:
        # sleep(0) releases the GIL for one expired clock_nanosleep: a spin that kept the GIL
        # would starve the driver and telemetry threads for up to the 5 ms switch interval.
        time.sleep(0.0)


class VirtualClock:
    """A clock that only moves when told to: for tests and faster-than-real-time runs.

    ``sleep_until`` jumps to the deadline plus ``oversleep_s`` (a model of the kernel's
    wake-up latency). Each ``now()`` call advances time by ``read_cost_s``, so a busy-wait
    spin on this clock terminates; with ``read_cost_s = 0`` do not use a busy-wait tail.
    """

    __slots__ = ("_now_s", "oversleep_s", "read_cost_s", "sleeps")

    def __init__(
        self, start_s: float = 0.0, *, oversleep_s: float = 0.0, read_cost_s: float = 0.0
    ) -> None:
        self._now_s = start_s
        self.oversleep_s = oversleep_s
        self.read_cost_s = read_cost_s
        self.sleeps = 0

    def now(self) -> float:
        self._now_s += self.read_cost_s
        return self._now_s

    def relax(self) -> None:
        pass

    def sleep_until(self, deadline_s: float) -> None:
        self.sleeps += 1
        if deadline_s > self._now_s:
            self._now_s = deadline_s + self.oversleep_s

    def advance(self, dt_s: float) -> None:
        """Let ``dt_s`` pass (a tick's work, a preemption)."""
        self._now_s += dt_s


@dataclass(frozen=True, slots=True)
class TickTiming:
    """What the loop tells each tick.

    seq: ticks run before this one (0 for the first).
    deadline_s: this tick's deadline, ``start + k * period`` on the loop's clock.
    woke_s: when the loop woke for it (after any busy-wait tail).
    lateness_s: ``woke_s - deadline_s`` (>= 0 on the real clock; below one period).
    compute_s: how long the previous tick's work took (0 for the first).
    skipped: deadlines skipped so far because the loop was a period or more late.
    overruns: ticks so far whose work ended after the next deadline.
    """

    seq: int
    deadline_s: float
    woke_s: float
    lateness_s: float
    compute_s: float
    skipped: int
    overruns: int


@dataclass(frozen=True, slots=True)
class LoopResult:
    """How a ``run()`` ended: ticks run, deadlines skipped, overruns, and why it stopped."""

    ticks: int
    skipped: int
    overruns: int
    longest_overrun_streak: int
    stop_requested: bool
    start_s: float
    end_s: float


class FixedRateLoop:
    """Calls ``tick(timing)`` once per period on the calling thread until it returns False.

    rate_hz: ticks per second, in (0, 1000]; default 100.
    tick: the work; return False to end the run. Exceptions propagate out of ``run()``.
    clock: time source (``MonotonicClock()`` by default; ``VirtualClock`` in tests).
    busy_wait_s: sleep until ``deadline - busy_wait_s``, then spin on ``clock.now()`` to
        the deadline; removes the kernel's oversleep at the cost of that much CPU per tick.
        Must be below one period; 0 disables it.
    warm, warm_lead_s: wake ``warm_lead_s`` before each deadline and call ``warm(deadline)``
        (the tick's read-only path: the tick then runs on warm caches, see _WARM_MARGIN_S);
        skipped when the wake is too late for it. 0 or no ``warm``: one sleep per tick.
    overrun_streak_fault: consecutive overruns that trip ``streak_tripped``.
    on_overrun_streak: called once (with the streak length) when the streak trips; it runs
        on the loop thread and must be quick.
    stats: if given, every tick's lateness and compute time are recorded into it (O(1));
        the lateness recorded is against the deadline the loop slept for, before skipping,
        so a 25 ms stall shows as 25 ms there even though the tick's own ``lateness_s`` is
        against the latest due deadline.
    """

    def __init__(
        self,
        rate_hz: float,
        tick: Callable[[TickTiming], bool],
        *,
        clock: Clock | None = None,
        busy_wait_s: float = 0.0,
        overrun_streak_fault: int = DEFAULT_OVERRUN_STREAK_FAULT,
        on_overrun_streak: Callable[[int], None] | None = None,
        stats: LoopStats | None = None,
        warm: Callable[[float], None] | None = None,
        warm_lead_s: float = 0.0,
    ) -> None:
        if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= MAX_RATE_HZ):
            raise LoopError(f"rate_hz must be in (0, {MAX_RATE_HZ:g}], got {rate_hz!r}")
        period_s = 1.0 / rate_hz
        if not (math.isfinite(busy_wait_s) and 0.0 <= busy_wait_s < period_s):
            raise LoopError(
                f"busy_wait_s must be in [0, period = {period_s:g} s), got {busy_wait_s!r}"
            )
        if not (math.isfinite(warm_lead_s) and 0.0 <= warm_lead_s < period_s):
            raise LoopError(f"warm_lead_s must be in [0, {period_s:g} s), got {warm_lead_s!r}")
        if overrun_streak_fault < 1:
            raise LoopError(f"overrun_streak_fault must be >= 1, got {overrun_streak_fault!r}")
        if stats is not None and stats.rate_hz != rate_hz:
            raise LoopError(f"stats are for {stats.rate_hz:g} Hz, the loop runs at {rate_hz:g} Hz")
        self.rate_hz: Final = float(rate_hz)
        self.period_s: Final = period_s
        self.busy_wait_s: Final = float(busy_wait_s)
        self.overrun_streak_fault: Final = overrun_streak_fault
        self._tick = tick
        self._warm = warm if warm_lead_s > 0.0 else None
        self.warm_lead_s: Final = float(warm_lead_s)
        self._clock: Clock = clock if clock is not None else MonotonicClock()
        self._on_streak = on_overrun_streak
        self._stats = stats
        # A plain attribute, not a threading.Event: setting it takes no lock, so it is safe
        # from a signal handler that interrupts the loop thread itself.
        self._stop = False
        self.overrun_streak = 0
        self.streak_tripped = False

    @property
    def clock(self) -> Clock:
        return self._clock

    def request_stop(self) -> None:
        """Ask ``run()`` to return before the next tick (thread- and signal-safe).

        The loop notices at its next wake-up, so within one period.
        """
        self._stop = True

    @property
    def stop_requested(self) -> bool:
        return self._stop

    def _stopping(self) -> bool:
        # A call, so type checkers do not narrow the flag across the loop body.
        return self._stop

    def run(self) -> LoopResult:
        """Run ticks until ``tick`` returns False or a stop is requested."""
        clock = self._clock
        period_s = self.period_s
        busy_s = self.busy_wait_s
        stats = self._stats
        start_s = clock.now()
        if stats is not None:
            stats.reset()
        k = 0
        seq = 0
        skipped = 0
        overruns = 0
        streak = 0
        longest = 0
        compute_s = 0.0
        end_s = start_s
        warm, lead_s = self._warm, self.warm_lead_s
        while not self._stopping():
            deadline_s = start_s + k * period_s
            if warm is not None:
                clock.sleep_until(deadline_s - lead_s)
                if clock.now() < deadline_s - _WARM_MARGIN_S:
                    warm(deadline_s)
            if busy_s > 0.0:
                clock.sleep_until(deadline_s - busy_s)
                woke_s = clock.now()
                while woke_s < deadline_s:
                    clock.relax()
                    woke_s = clock.now()
            else:
                clock.sleep_until(deadline_s)
                woke_s = clock.now()
            if self._stopping():  # requested while asleep
                break
            late_s = raw_late_s = woke_s - deadline_s
            if late_s >= period_s:
                missed = int(late_s // period_s)
                k += missed
                skipped += missed
                deadline_s = start_s + k * period_s
                late_s = woke_s - deadline_s
            timing = TickTiming(seq, deadline_s, woke_s, late_s, compute_s, skipped, overruns)
            keep_going = self._tick(timing)
            end_s = clock.now()
            compute_s = end_s - woke_s
            seq += 1
            k += 1
            if end_s > start_s + k * period_s:
                overruns += 1
                streak += 1
                if streak > longest:
                    longest = streak
                if streak == self.overrun_streak_fault:
                    self.streak_tripped = True
                    if self._on_streak is not None:
                        self._on_streak(streak)
            else:
                streak = 0
            self.overrun_streak = streak
            if stats is not None:
                stats.record(raw_late_s, compute_s, woke_s, skipped, overruns)
            if not keep_going:
                break
        return LoopResult(
            ticks=seq,
            skipped=skipped,
            overruns=overruns,
            longest_overrun_streak=longest,
            stop_requested=self._stop,
            start_s=start_s,
            end_s=end_s,
        )
