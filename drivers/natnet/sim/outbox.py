"""Frames on their way out of the simulated Motive: send times, and the wire's fates."""

from __future__ import annotations

import heapq
import math

from drivers.natnet.sim.faults import Delivery

__all__ = ["Outbox"]


class Outbox:
    """Packets waiting for their send time, with drops, duplicates and reorders applied.

    A reordered frame is held back and goes out right after the next frame. Owned by the
    server's thread.
    """

    def __init__(self) -> None:
        self._pending: list[tuple[float, int, bytes]] = []  # (send time, sequence, packet)
        self._held: bytes | None = None
        self._sequence = 0

    @property
    def next_s(self) -> float:
        """The earliest send time waiting (inf when none)."""
        return self._pending[0][0] if self._pending else math.inf

    @property
    def empty(self) -> bool:
        """Nothing waiting and nothing held back."""
        return not self._pending and self._held is None

    def put(self, send_s: float, packet: bytes, fate: Delivery) -> None:
        """Queue ``packet`` for ``send_s`` as its drawn ``fate`` says."""
        if fate is Delivery.DROP:
            return
        if fate is Delivery.REORDER and self._held is None:
            self._held = packet
            return
        self._push(send_s, packet)
        if fate is Delivery.DUPLICATE:
            self._push(send_s, packet)
        if self._held is not None:
            self._push(send_s, self._held)
            self._held = None

    def _push(self, send_s: float, packet: bytes) -> None:
        self._sequence += 1
        heapq.heappush(self._pending, (send_s, self._sequence, packet))

    def pop_due(self, now_s: float) -> bytes | None:
        """The next packet due by ``now_s``, or None."""
        if self._pending and self._pending[0][0] <= now_s:
            return heapq.heappop(self._pending)[2]
        return None
