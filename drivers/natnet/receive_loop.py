"""The loop of the NatNet client's receive thread: one poll over both sockets.

One wake per datagram (or per ``POLL_S`` without one). While datagrams come one at a
time (the stream: 120 a second, 8 ms apart) a wake reads one and stops, without the read
that would fail for want of a second. A wake within ``BURST_GAP_S`` of the one before
means more are queued: it reads up to ``DRAIN_BATCH`` datagrams of a socket through the
``Receiver`` and publishes only the newest frame among them, so a flood (foreign or not)
can delay the pose by one batch, never starve it. The periodic work (connects,
keep-alives, the diagnosis) runs at most every ``POLL_S``, not on every frame.
"""

from __future__ import annotations

import logging
import select
import socket
import threading
import time
from collections.abc import Callable, Sequence
from typing import Final

from drivers.natnet.arrival import ANCILLARY_BYTES, arrival_s
from drivers.natnet.protocol import MAX_PACKET_BYTES
from drivers.natnet.receiver import Receiver
from drivers.natnet.rigidbodies import BodyFrame

__all__ = ["BURST_GAP_S", "DRAIN_BATCH", "POLL_S", "ReceiveLoop"]

logger = logging.getLogger(__name__)

POLL_S: Final = 0.02
# Datagrams read per wake-up before the newest frame is published and the periodic work
# runs.
DRAIN_BATCH: Final = 64
# A wake this soon after the one before reads a batch: a poll over a socket that still
# holds datagrams returns at once, and streams come far slower (a Motive at 360 Hz: 2.8 ms
# apart). The read that fails after each frame (raised and caught) took a fifth of the
# thread's CPU in a profile of ``qbotd sim`` (README, "Performance").
BURST_GAP_S: Final = 0.001
_POLL_MS: Final = int(POLL_S * 1000)
_READABLE: Final = select.POLLIN | select.POLLERR


class ReceiveLoop:
    """The receive thread's loop over ``rx``; ``periodic(now)`` is its periodic work.

    ``run`` is called on the receive thread alone, which alone writes ``wakes``; other
    threads read it bare (an int).
    """

    def __init__(
        self, rx: Receiver, clock: Callable[[], float], periodic: Callable[[float], None]
    ) -> None:
        self._rx = rx
        self._clock = clock
        self._periodic = periodic
        self.wakes = 0  # receive-thread wake-ups

    def run(self, sockets: Sequence[socket.socket], stop: threading.Event) -> None:
        """Serve ``sockets`` until ``stop`` is set."""
        poller = select.poll()
        by_fd = {}
        for sock in sockets:
            poller.register(sock, _READABLE)
            by_fd[sock.fileno()] = sock
        buffer = bytearray(MAX_PACKET_BYTES)  # the receive thread's alone
        next_periodic_s = last_wake_s = 0.0
        clock = self._clock
        while not stop.is_set():
            ready = poller.poll(_POLL_MS)
            self.wakes += 1
            now = clock()
            batch = DRAIN_BATCH if now - last_wake_s < BURST_GAP_S else 1
            last_wake_s = now
            for fd, _ in ready:
                self._drain(by_fd[fd], buffer, batch)
            if now >= next_periodic_s:
                next_periodic_s = now + POLL_S
                self._periodic(now)

    def _drain(self, sock: socket.socket, buffer: bytearray, batch: int) -> None:
        newest: BodyFrame | None = None
        newest_s = 0.0
        rx, clock = self._rx, self._clock
        buffers = [buffer]
        for _ in range(batch):
            try:
                length, ancillary, _, source = sock.recvmsg_into(buffers, ANCILLARY_BYTES)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:  # e.g. ICMP port unreachable surfaced as ECONNREFUSED
                logger.debug("receive failed: %s", exc)
                break
            # when it arrived, not when this thread got to read it (drivers.natnet.arrival)
            received_s = arrival_s(ancillary, clock(), time.time()) if ancillary else clock()
            frame = rx.datagram(buffer, length, source, received_s)
            if frame is not None:
                newest, newest_s = frame, received_s
        if newest is not None:
            rx.publish(newest, newest_s)
