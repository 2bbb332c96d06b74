"""How long the base has been silent, as seen by a reader that was listening (no I/O).

A packet's age by the wall clock is not the base's silence: a reader thread that was
descheduled, or waited for the GIL, leaves packets waiting in the port's buffer while the
clock runs. So silence is counted only over time the reader provably listened: a read
that returned nothing listened from its start for the port's read timeout (or until it
returned, if sooner); a read that returned bytes listened from its start. The silence is
then ``heard_until_s - packet_s``, a lower bound on the base's true silence. The reader
waits in each read until that silence would pass the next limit (read_timeout_s), so a
streaming base wakes it once a packet and a quiet one is seen past each limit at once. A reader that
has not come back from the port for ``stall_s`` is not listening at all: then the wall
clock counts again, so a dead or wedged reader still ends in a fault.
"""

from __future__ import annotations

__all__ = ["ListeningClock"]

# A read that may show the silence past a limit waits this much past it (a silence equal
# to the limit is not past it); no read waits less than the floor (no spinning).
_PAST_LIMIT_S = 0.001
_MIN_WAIT_S = 0.001


class ListeningClock:
    """The reader's record of listening; the driver's lock serialises access.

    stall_s: a reader not back from the port for this long counts as not listening.
    """

    def __init__(self, stall_s: float) -> None:
        if not stall_s > 0.0:
            raise ValueError(f"stall_s must be > 0, got {stall_s}")
        self._stall_s = stall_s
        self.packet_s = 0.0  # end of the read that brought the newest valid packet
        self.heard_until_s = 0.0  # the reader listened, and heard no packet, up to here
        self.polled_s = 0.0  # end of the newest read (the reader was alive then)

    def on_connect(self, now: float) -> None:
        """A new link: silence counts from now."""
        self.packet_s = self.heard_until_s = self.polled_s = now

    def on_read(self, started_s: float, ended_s: float, *, got_bytes: bool,
                timeout_s: float) -> None:
        """A read returned (with or without bytes) at ``ended_s``."""
        if got_bytes or timeout_s <= 0.0:
            heard = started_s
        else:
            heard = min(ended_s, started_s + timeout_s)
        self.heard_until_s = max(self.heard_until_s, heard)
        self.polled_s = ended_s

    def on_packet(self, read_ended_s: float) -> None:
        """The read that ended at ``read_ended_s`` completed a valid feedback packet."""
        self.packet_s = max(self.packet_s, read_ended_s)

    def silence_s(self, now: float) -> float:
        """The base's silence at ``now``: listened-to time without a packet."""
        if now - self.polled_s > self._stall_s:
            return now - self.packet_s
        return max(0.0, self.heard_until_s - self.packet_s)

    def read_timeout_s(self, now: float, *limits_s: float) -> float:
        """How long a read starting at ``now`` may wait for bytes: until the listened
        silence would pass the next of the ascending ``limits_s``, at most half the stall
        limit (a waiting reader is never taken for a stalled one)."""
        silence_s = max(0.0, self.heard_until_s - self.packet_s)
        wait_s = self._stall_s
        for limit_s in limits_s:
            if silence_s <= limit_s:
                wait_s = self.packet_s + limit_s + _PAST_LIMIT_S - now
                break
        return min(max(wait_s, _MIN_WAIT_S), 0.5 * self._stall_s)
