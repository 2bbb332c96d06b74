"""How regularly the simulated firmware wrote: the longest gap between two packets.

A real Kobuki streams every 20 ms whatever its host does; the simulated one is a Python
process, and a host that stalls it (a throttled vCPU, the GIL held by a stalled thread)
makes the base's silence real. The world simulator reports the longest gap on exit, so a
daemon's "feedback silent" fault can be put down to the simulator or to the daemon.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["GapLog", "PacketGaps"]


@dataclass(frozen=True)
class PacketGaps:
    """longest_s: the longest time between two packets written; at_s: when it ended
    (monotonic); start_late_s: how late after the previous packet plus one period the tick
    that ended it began (large: no ticker thread could run; small: the tick itself was
    stalled); over: gaps longer than ``over_s``."""

    longest_s: float
    at_s: float
    start_late_s: float
    over: int
    over_s: float


class GapLog:
    """Written by whichever ticker thread runs the tick, under the firmware's lock."""

    def __init__(self, period_s: float, over_s: float) -> None:
        self._period_s = period_s
        self._over_s = over_s
        self._last_s: float | None = None
        self._longest = PacketGaps(0.0, 0.0, 0.0, 0, over_s)
        self._over = 0

    def on_write(self, tick_s: float, written_s: float) -> None:
        """A packet went out at ``written_s`` from the tick that began at ``tick_s``."""
        last_s, self._last_s = self._last_s, written_s
        if last_s is None:
            return
        gap_s = written_s - last_s
        if gap_s > self._over_s:
            self._over += 1
        if gap_s > self._longest.longest_s:
            late_s = max(0.0, tick_s - last_s - self._period_s)
            self._longest = PacketGaps(gap_s, written_s, late_s, self._over, self._over_s)

    def reset(self) -> None:
        """The stream stopped on purpose (a silence or an unplug fault): no gap across it."""
        self._last_s = None

    def summary(self) -> PacketGaps:
        g = self._longest
        return PacketGaps(g.longest_s, g.at_s, g.start_late_s, self._over, self._over_s)
