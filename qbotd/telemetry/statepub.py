"""How ticks and events reach zenoh: put from the caller's thread, or through a queue and a thread.

``DirectPublisher`` (``[telemetry] state_publish = "loop"``) encodes and puts on the thread
that calls ``publish_tick`` (the control loop). With congestion control DROP a put is an
enqueue into zenoh's own transmission pipeline: it never waits for the network or a
subscriber, only, when the link's queue is full (a dead peer, before its lease expires),
up to zenoh's ``wait_before_drop`` (1 ms by default) before the sample is dropped. The
binding releases the GIL inside the put, so the caller can lose up to one switch interval
to another runnable Python thread there.
``QueuedPublisher`` (``"thread"``, the default) hands the tick to its own thread
(``qbotd-telemetry``) through a bounded drop-oldest queue; the thread encodes and puts: one
thread wake per tick, but the loop thread never releases the GIL for telemetry.

Counters: ``published_*`` and ``errors`` are written by whichever thread puts (the
loop thread for ticks, under ``_lock`` for events and the queued thread), read anywhere.
"""

from __future__ import annotations

import logging
import queue
import struct
import threading
import time
from typing import Any, Final, Protocol

import zenoh

from qbotd.runtime.records import Event, TickRecord
from qbotd.telemetry.schema import encode_event
from qbotd.telemetry.stateenc import encode_state

__all__ = ["DirectPublisher", "QueuedPublisher", "StatePublisher", "make_state_publisher"]

logger = logging.getLogger(__name__)

EVENT_QUEUE: Final = 128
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
    """A bounded drop-oldest hand-off drained by the ``qbotd-telemetry`` thread.

    One ``queue.SimpleQueue`` (C, one futex wake per put when the thread waits, no Python
    locks or Conditions) carries ticks and events in arrival order; when ``tick_queue`` items
    wait, the producer takes the oldest out first (a tick: counted in dropped_ticks; an
    event is put back, never dropped for ticks). The thread owns the puts and their counters.
    """

    def __init__(self, tick_queue: int) -> None:
        super().__init__()
        self._items: queue.SimpleQueue[TickRecord | Event | None] = queue.SimpleQueue()
        self._bound = tick_queue
        self._thread: threading.Thread | None = None

    def start(self, state: Any, event: Any) -> None:
        self._state, self._event = state, event
        self._thread = threading.Thread(target=self._run, name="qbotd-telemetry", daemon=True)
        self._thread.start()

    def publish_tick(self, rec: TickRecord) -> None:
        items = self._items
        if items.qsize() >= self._bound:  # the thread is behind: make room, oldest first
            self._drop_oldest()
        items.put(rec)

    def _drop_oldest(self) -> None:
        try:
            oldest = self._items.get_nowait()
        except queue.Empty:
            return
        if isinstance(oldest, TickRecord):
            with self._lock:
                self.dropped_ticks += 1
        else:
            self._items.put(oldest)  # an event (or the stop mark) goes round again

    def publish_event(self, ev: Event) -> None:
        if self._items.qsize() >= self._bound + EVENT_QUEUE:
            with self._lock:
                self.dropped_events += 1
            return
        self._items.put(ev)

    def close(self, drain_timeout_s: float) -> None:
        deadline = time.monotonic() + drain_timeout_s
        while not self._items.empty() and time.monotonic() < deadline:
            time.sleep(0.005)
        self._items.put(None)
        if self._thread is not None:
            self._thread.join(timeout=0.2)  # daemon thread: a put stuck in zenoh cannot hold exit

    def _run(self) -> None:
        get, state, event = self._items.get, self._state, self._event
        while (item := get()) is not None:
            try:
                if type(item) is TickRecord:
                    state.put(encode_state(item))
                    self.published_ticks += 1
                else:
                    event.put(encode_event(item))  # type: ignore[arg-type]
                    self.published_events += 1
            except _PUT_ERRORS as exc:
                self._failed(exc)


def make_state_publisher(mode: str, tick_queue: int) -> DirectPublisher | QueuedPublisher:
    """``"loop"``: DirectPublisher; ``"thread"``: QueuedPublisher with ``tick_queue``."""
    return DirectPublisher() if mode == "loop" else QueuedPublisher(tick_queue)
