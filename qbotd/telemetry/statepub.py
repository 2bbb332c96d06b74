"""How ticks and events reach zenoh: put from the caller's thread, or through a queue and a thread.

``DirectPublisher`` (``[telemetry] state_publish = "loop"``) encodes and puts on the thread
that calls ``publish_tick`` (the control loop). With congestion control DROP a put is an
enqueue into zenoh's own transmission pipeline: it never waits for the network or a
subscriber, only, when the link's queue is full (a dead peer, before its lease expires),
up to zenoh's ``wait_before_drop`` (1 ms by default) before the sample is dropped. The
binding releases the GIL inside the put, so the caller can lose up to one switch interval
to another runnable Python thread there.
``QueuedPublisher`` (``"thread"``) appends to a bounded drop-oldest queue; its own thread
(``qbotd-telemetry``) encodes and puts: one thread wake and one GIL hand-off per tick.

Counters: ``published_*`` and ``errors`` are written by whichever thread puts (the
loop thread for ticks, under ``_lock`` for events and the queued thread), read anywhere.
"""

from __future__ import annotations

import collections
import logging
import struct
import threading
import time
from typing import Any, Final, Protocol

import zenoh

from qbotd.records import Event, TickRecord
from qbotd.telemetry.schema import encode_event
from qbotd.telemetry.stateenc import encode_state

__all__ = ["DirectPublisher", "QueuedPublisher", "StatePublisher", "make_state_publisher"]

logger = logging.getLogger(__name__)

EVENT_QUEUE: Final = 128
_IDLE_WAIT_S: Final = 0.1
_PUT_ERRORS: Final = (zenoh.ZError, TypeError, ValueError, OverflowError, struct.error)


class StatePublisher(Protocol):
    """What Telemetry needs of a publishing strategy."""

    published_ticks: int
    published_events: int
    dropped_ticks: int
    dropped_events: int
    errors: int

    def start(self, state: Any, event: Any) -> None: ...
    def publish_tick(self, rec: TickRecord) -> None: ...
    def publish_event(self, ev: Event) -> None: ...
    def close(self, drain_timeout_s: float) -> None: ...


class _Counts:
    def __init__(self) -> None:
        self.published_ticks = self.published_events = 0
        self.dropped_ticks = self.dropped_events = self.errors = 0
        self._lock = threading.Lock()
        self._warned = False

    def _failed(self, exc: Exception) -> None:
        with self._lock:
            self.errors += 1
            first, self._warned = not self._warned, True
        if first:  # once: a broken session must not log on every tick
            logger.warning("telemetry put failed (counted from now on, not logged): %s", exc)


class DirectPublisher(_Counts):
    """Encode and put on the calling thread (the control loop); no thread of its own."""

    def start(self, state: Any, event: Any) -> None:
        self._state, self._event = state, event

    def publish_tick(self, rec: TickRecord) -> None:
        try:
            self._state.put(encode_state(rec))
        except _PUT_ERRORS as exc:
            self._failed(exc)
            return
        self.published_ticks += 1  # the loop thread's alone

    def publish_event(self, ev: Event) -> None:
        try:
            self._event.put(encode_event(ev))
        except _PUT_ERRORS as exc:
            self._failed(exc)
            return
        with self._lock:  # events come from the loop thread and the recorder's
            self.published_events += 1

    def close(self, drain_timeout_s: float) -> None:
        pass


class QueuedPublisher(_Counts):
    """A bounded drop-oldest queue drained by the ``qbotd-telemetry`` thread.

    The deques and the drop counters are guarded by ``_qlock``; the thread owns the puts.
    """

    def __init__(self, tick_queue: int) -> None:
        super().__init__()
        self._ticks: collections.deque[TickRecord] = collections.deque(maxlen=tick_queue)
        self._events: collections.deque[Event] = collections.deque(maxlen=EVENT_QUEUE)
        self._qlock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self, state: Any, event: Any) -> None:
        self._state, self._event = state, event
        self._thread = threading.Thread(target=self._run, name="qbotd-telemetry", daemon=True)
        self._thread.start()

    def publish_tick(self, rec: TickRecord) -> None:
        with self._qlock:
            if len(self._ticks) == self._ticks.maxlen:
                self.dropped_ticks += 1
            self._ticks.append(rec)
        self._wake.set()

    def publish_event(self, ev: Event) -> None:
        with self._qlock:
            if len(self._events) == self._events.maxlen:
                self.dropped_events += 1
            self._events.append(ev)
        self._wake.set()

    def close(self, drain_timeout_s: float) -> None:
        deadline = time.monotonic() + drain_timeout_s
        while (self._ticks or self._events) and time.monotonic() < deadline:
            self._wake.set()
            time.sleep(0.005)
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=0.2)  # daemon thread: a put stuck in zenoh cannot hold exit

    def _next(self) -> Event | TickRecord | None:
        with self._qlock:
            if self._events:
                return self._events.popleft()
            if self._ticks:
                return self._ticks.popleft()
            self._wake.clear()
            return None

    def _run(self) -> None:
        while not self._stop.is_set():
            item = self._next()
            if item is None:
                self._wake.wait(_IDLE_WAIT_S)
                continue
            try:
                if isinstance(item, TickRecord):
                    self._state.put(encode_state(item))
                    self.published_ticks += 1
                else:
                    self._event.put(encode_event(item))
                    self.published_events += 1
            except _PUT_ERRORS as exc:
                self._failed(exc)


def make_state_publisher(mode: str, tick_queue: int) -> DirectPublisher | QueuedPublisher:
    """``"loop"``: DirectPublisher; ``"thread"``: QueuedPublisher with ``tick_queue``."""
    return DirectPublisher() if mode == "loop" else QueuedPublisher(tick_queue)
