"""How long the base has been silent, as seen by a reader that was listening (no I/O).

A packet's age by the wall clock is not the base's silence: a reader thread that was
descheduled, or waited for the GIL, leaves packets waiting in the port's buffer while the
clock runs. So silence is the time the reader provably listened since the newest valid
packet, summed read by read: a read that returned nothing listened for the port's read
timeout (or until it returned, if sooner); a read that returned bytes listened until it
returned; the short gap between two reads (the reader parsing) counts up to
``_GAP_CREDIT_S``. The sum is a lower bound on the base's true silence.

A read that came back late (more than ``_LATE_S`` after its timeout) shows its thread was
off the CPU, and the pause may have covered the whole wait: a host that throttles the whole
machine for 100 to 150 ms freezes a simulated base and the reader alike, and a reader
credited with its wait would see a silence no base had (seen: every run beside two CPU
hogs faulted at 101 ms). So a late read is credited with nothing, and no read waits
longer than ``_MAX_WAIT_S``: a pause longer than one wait then always shows as a late
read, and at most one wait of a pause can pass for listening. (A streaming base wakes
the reader every packet, 20 ms apart, so the cap costs nothing until the base is quiet.)

The reader waits in each read until the silence would pass the next limit
(read_timeout_s), so a streaming base wakes it once a packet and a quiet one is seen past
each limit at once. Whatever the credit, a base unheard for ``stall_s`` by the wall clock
is silent (a dead or wedged reader, or load that hides a dead base, ends in a fault): the
driver sets it to its reopen limit (1 s by default), so a reader starved of the GIL for
half a second is still not a silent base, and load delays a fault by that much at most.
"""

from __future__ import annotations

__all__ = ["ListeningClock"]

# A read that may show the silence past a limit waits this much past it (a silence equal
# to the limit is not past it); no read waits less than the floor (no spinning).
_PAST_LIMIT_S = 0.001
_MIN_WAIT_S = 0.001
# The gap between two reads counts as listening up to this (parsing takes well under it;
# a longer gap is a pause of the reader, and bytes that came meanwhile wait in the port).
_GAP_CREDIT_S = 0.005
# A read back later than this past its timeout was paused (woken late by more than any
# scheduler's ordinary latency: 0.1 to 2 ms measured on the loaded 2-core machine).
_LATE_S = 0.005
# The longest wait of one read (a quarter of the default 100 ms limit; see above).
_MAX_WAIT_S = 0.025


class ListeningClock:
    """The reader's record of listening; the driver's lock serialises access.

    stall_s: the wall-clock bound (a base unheard for this long is silent whatever the
    reader's listening shows).
    """

    def __init__(self, stall_s: float) -> None:
        if not stall_s > 0.0:
            raise ValueError(f"stall_s must be > 0, got {stall_s}")
        self._stall_s = stall_s
        self.packet_s = 0.0  # end of the read that brought the newest valid packet
        self.listened_s = 0.0  # listening credited since then (the silence)
        self.polled_s = 0.0  # end of the newest read (the reader was alive then)
        # Wall time not credited as listening (paused reads, long gaps between reads,
        # lateness): the base's silence by the wall clock is the listened silence plus
        # what this grew by since the newest packet.
        self.unheard_s = 0.0

    def on_connect(self, now: float) -> None:
        """A new link: silence counts from now."""
        self.packet_s = self.polled_s = now
        self.listened_s = 0.0

    def on_read(self, started_s: float, ended_s: float, *, got_bytes: bool,
                timeout_s: float) -> None:
        """A read returned (with or without bytes) at ``ended_s``."""
        idle_s = max(0.0, started_s - self.polled_s)
        gap_s = min(idle_s, _GAP_CREDIT_S)
        waited_s = max(0.0, ended_s - started_s)
        if timeout_s <= 0.0:
            credit_s = waited_s
        elif waited_s - timeout_s > _LATE_S:
            credit_s = 0.0  # paused: perhaps for the whole wait
        else:
            credit_s = min(waited_s, timeout_s)
        self.listened_s += gap_s + credit_s
        self.unheard_s += (idle_s - gap_s) + (waited_s - credit_s)
        self.polled_s = max(self.polled_s, ended_s)

    def on_packet(self, read_ended_s: float) -> None:
        """The read that ended at ``read_ended_s`` completed a valid feedback packet."""
        if read_ended_s >= self.packet_s:
            self.packet_s = read_ended_s
            self.listened_s = 0.0

    def silence_s(self, now: float) -> float:
        """The base's silence at ``now``: listened-to time without a packet."""
        if now - self.packet_s > self._stall_s:
            return now - self.packet_s
        return self.listened_s

    def read_timeout_s(self, now: float, *limits_s: float) -> float:
        """How long a read starting at ``now`` may wait for bytes: until the listened
        silence would pass the next of the ascending ``limits_s``, at most ``_MAX_WAIT_S``
        and half the stall limit (a waiting reader is never taken for a stalled one)."""
        gap_s = min(max(0.0, now - self.polled_s), _GAP_CREDIT_S)
        silence_s = self.listened_s + gap_s
        wait_s = self._stall_s
        for limit_s in limits_s:
            if silence_s <= limit_s:
                wait_s = limit_s + _PAST_LIMIT_S - silence_s
                break
        return min(max(wait_s, _MIN_WAIT_S), _MAX_WAIT_S, 0.5 * self._stall_s)
