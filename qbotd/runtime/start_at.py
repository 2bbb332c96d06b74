"""Timed starts: a start command's wall-clock instant placed on the loop's monotonic clock.

The clock robots share across machines is the wall clock (NTP- or PTP-disciplined); the
loop runs on the monotonic clock. A timed start converts its instant once, when the loop
applies the start, and trajectory time 0 is then that instant itself, not the first tick
after it: a robot whose loop ticks 7 ms after the instant runs its first tick at t = 7 ms,
so the trajectory clocks of robots started with one instant agree. Until the instant the
run is ``starting`` and the base is commanded to zero; a stop or a fault cancels it.

Ownership: the loop thread owns :class:`TimedStart` (``Daemon.timed``) and is the only
writer of its ``info`` and ``last_stop_wall_s``; the status and command threads only read
those two, each a frozen value or a float replaced in one store (atomic under the GIL).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from datetime import UTC, datetime

from qbotd.config import RunSection

__all__ = ["StartInfo", "TimedStart", "iso_wall", "wall_minus_monotonic"]


def wall_minus_monotonic() -> float:
    """The wall clock minus the monotonic clock now, s (what converts one to the other)."""
    return time.time() - time.monotonic()


def iso_wall(wall_s: float) -> str:
    """A wall-clock instant as ISO 8601 UTC with milliseconds."""
    return datetime.fromtimestamp(wall_s, tz=UTC).isoformat(timespec="milliseconds")


@dataclass(frozen=True, slots=True)
class StartInfo:
    """When a run began, on the wall clock (status ``run_start``).

    run: the run's number; at_wall_s: the instant the start asked for (None: an untimed
    start); started_wall_s: the tick that began the run (its first command on the
    trajectory); t0_wall_s: trajectory time 0 (the instant itself for a timed start).
    """

    run: int
    at_wall_s: float | None
    started_wall_s: float
    t0_wall_s: float

    def to_dict(self) -> dict[str, float | int | None]:
        """The status map's ``run_start`` value."""
        return asdict(self)


class TimedStart:
    """The pending instant of a timed start, on the monotonic clock (loop thread only).

    run: ``[run]`` (``max_start_delay_s`` bounds how far ahead an instant may be);
    offset: the wall clock minus the monotonic clock now (injected for tests).
    """

    def __init__(
        self, run: RunSection, *, offset: Callable[[], float] = wall_minus_monotonic
    ) -> None:
        self._max_delay_s = run.max_start_delay_s
        self._offset = offset
        self._at_s: float | None = None  # the pending instant, monotonic
        self.at_wall_s: float | None = None  # the same instant as asked for
        self.info: StartInfo | None = None  # when the latest run began
        self.last_stop_wall_s: float | None = None  # when the loop last applied a stop

    @property
    def pending(self) -> bool:
        """Whether a start waits for its instant (the base is held at zero until then)."""
        return self._at_s is not None

    def wall_of(self, mono_s: float) -> float:
        """A monotonic instant on the wall clock."""
        return mono_s + self._offset()

    def stopped(self, now_s: float) -> None:
        """The loop applied a stop at ``now_s`` (a command reply reports when)."""
        self.last_stop_wall_s = self.wall_of(now_s)

    def arm(self, at_wall_s: float, now_s: float) -> str | None:
        """Wait for ``at_wall_s``; or the refusal when it is past or too far ahead."""
        at_s = at_wall_s - self._offset()
        ahead_s = at_s - now_s
        if ahead_s <= 0.0:
            return (
                f"refused: the start instant {iso_wall(at_wall_s)} is {-ahead_s:.3f} s in the "
                "past here (are the robots' wall clocks synchronised?)"
            )
        if ahead_s > self._max_delay_s:
            return (
                f"refused: the start instant {iso_wall(at_wall_s)} is {ahead_s:.1f} s ahead, "
                f"beyond run.max_start_delay_s ({self._max_delay_s:g} s)"
            )
        self._at_s, self.at_wall_s = at_s, at_wall_s
        return None

    def due(self, now_s: float) -> float | None:
        """The instant (monotonic) once ``now_s`` reached it, clearing it; else None."""
        at_s = self._at_s
        if at_s is None or now_s < at_s:
            return None
        self._at_s = None
        return at_s

    def cancel(self) -> None:
        """Forget the pending instant (a stop or a fault ended the run before it)."""
        self._at_s = self.at_wall_s = None

    def begin(self, run: int, t0_s: float, now_s: float, why: str) -> str:
        """Run ``run`` begins at ``now_s`` with trajectory time 0 at ``t0_s``: keeps its
        StartInfo; the ``running`` event's detail (``why``, or the instant and the lag)."""
        offset_s = self._offset()
        info = StartInfo(run, self.at_wall_s, now_s + offset_s, t0_s + offset_s)
        self.info, self.at_wall_s = info, None  # the next start is untimed unless it says so
        if info.at_wall_s is None:
            return why
        lag_ms = (now_s - t0_s) * 1e3
        return f"timed start at {iso_wall(info.at_wall_s)}, first tick {lag_ms:.1f} ms after"
