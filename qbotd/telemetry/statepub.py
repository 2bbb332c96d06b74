"""How ticks and events reach zenoh: put from the caller's thread, or through a queue and a thread.

``DirectPublisher`` (``[telemetry] state_publish = "loop"``, the default) encodes and puts
on the thread that calls ``publish_tick`` (the control loop). With congestion control DROP
a put is an enqueue into zenoh's own transmission pipeline: it never waits for the network
or a subscriber, only, when the link's queue is full (a dead peer, before its lease expires),
up to zenoh's ``wait_before_drop`` (1 ms by default) before the sample is dropped. The
binding releases the GIL inside the put, so the caller can lose up to one switch interval
to another runnable Python thread there.
``QueuedPublisher`` (``"thread"``) hands the tick to its own thread
(``qbotd-telemetry``) through a bounded drop-oldest queue (``qbotd.runtime.dropqueue``);
the thread encodes and puts: one thread wake per tick, but the loop thread never releases
the GIL for telemetry.

Counters: ``published_*`` and ``errors`` are written by whichever thread puts (the
loop thread for ticks, under ``_lock`` for events and the queued thread), read anywhere.
"""

from __future__ import annotations

import logging
import struct
import threading
import time
from typing import Any, Final, Protocol

import zenoh

from qbotd.config.words import StatePublish
from qbotd.runtime.dropqueue import DropOldestQueue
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
    errors: int

    @property
    def dropped_ticks(self) -> int: ...
    @property
    def dropped_events(self) -> int: ...

    def start(self, state: Any, event: Any) -> None: ...
    def publish_tick(self, rec: TickRecord) -> None: ...
    def publish_event(self, ev: Event) -> None: ...
    def close(self, drain_timeout_s: float) -> None: ...


class _Counts:
    def __init__(self) -> None:
        self.published_ticks = self.published_events = self.errors = 0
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

    dropped_ticks = dropped_events = 0  # nothing waits, nothing is dropped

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
    """A bounded drop-oldest hand-off (qbotd.runtime.dropqueue) drained by ``qbotd-telemetry``.

    One queue carries ticks and events in arrival order; when ``tick_queue`` items wait, a
    tick makes room by dropping the oldest (a tick: counted in dropped_ticks; an event goes
    round again, never dropped for ticks). An event is refused (dropped_events) only when
    ``EVENT_QUEUE`` more wait. The thread owns the puts and their counters.
    """

    def __init__(self, tick_queue: int) -> None:
        super().__init__()
        self._items: DropOldestQueue[TickRecord | Event] = DropOldestQueue(
            tick_queue, keep=_is_event, overflow=EVENT_QUEUE
        )
        self._thread: threading.Thread | None = None

    @property
    def dropped_ticks(self) -> int:
        return self._items.dropped

    @property
    def dropped_events(self) -> int:
        return self._items.refused

    def start(self, state: Any, event: Any) -> None:
        self._state, self._event = state, event
        self._thread = threading.Thread(target=self._run, name="qbotd-telemetry", daemon=True)
        self._thread.start()

    def publish_tick(self, rec: TickRecord) -> None:
        self._items.put(rec)

    def publish_event(self, ev: Event) -> None:
        self._items.offer(ev)

    def close(self, drain_timeout_s: float) -> None:
        items = self._items
        deadline = time.monotonic() + drain_timeout_s
        while len(items) and time.monotonic() < deadline:
            time.sleep(0.005)
        items.close()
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


def _is_event(item: TickRecord | Event) -> bool:
    return type(item) is not TickRecord


def make_state_publisher(mode: StatePublish, tick_queue: int) -> DirectPublisher | QueuedPublisher:
    """``"loop"``: DirectPublisher; ``"thread"``: QueuedPublisher with ``tick_queue``."""
    return DirectPublisher() if mode == "loop" else QueuedPublisher(tick_queue)
