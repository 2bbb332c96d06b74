"""A bounded hand-off from the loop to a consumer thread that drops the oldest when full.

The loop must never wait for an output: when the consumer falls behind, the newest item
goes in and the oldest waiting one is dropped and counted. Used by the telemetry
publisher (``qbotd.telemetry.statepub``), the run recordings (``qbotd.recording.run``) and
the recorder (``qbotd.recording.recorder``).

Owner: each queue belongs to the output that makes it, which says in a comment who puts
(the loop thread, and for events whoever reports them) and who takes (its own thread).
Thread-safety: any thread may put and any may take; the items sit in a
``queue.SimpleQueue`` (C: a put is one futex wake when a taker waits, no Python lock or
Condition on the way), so the common put costs no Python lock. The counters are written
under ``_lock`` (taken only to drop or refuse) and read by anyone. Under concurrent puts
the bound can be passed by one item a putting thread, never more.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Final, Generic, TypeVar

__all__ = ["DropOldestQueue"]

T = TypeVar("T")


class _Closed:
    """The mark close() leaves: every taker that meets it puts it back and gets None."""


_CLOSED: Final = _Closed()


class DropOldestQueue(Generic[T]):
    """At most ``capacity`` items waiting (``put`` drops the oldest to make room).

    keep: items never dropped to make room (they go round to the back again, and the new
    item still goes in); overflow: how many items past ``capacity`` ``offer`` still takes.
    ``dropped`` counts what ``put`` lost: the oldest dropped to make room, and items put
    after ``close``; ``refused`` counts the offers turned away (past capacity + overflow,
    or after ``close``).
    """

    def __init__(
        self, capacity: int, *, keep: Callable[[T], bool] | None = None, overflow: int = 0
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1, got {capacity}")
        if overflow < 0:
            raise ValueError(f"overflow must be >= 0, got {overflow}")
        self.capacity = capacity
        self._limit = capacity + overflow
        self._keep = keep
        self._items: queue.SimpleQueue[T | _Closed] = queue.SimpleQueue()
        self._lock = threading.Lock()  # guards the counters below; never held while waiting
        self._closed = False  # set once by close(); read by the putting threads
        self.dropped = 0
        self.refused = 0

    def __len__(self) -> int:
        """How many wait (the close mark counts, once closed)."""
        return self._items.qsize()

    @property
    def closed(self) -> bool:
        return self._closed

    def put(self, item: T) -> None:
        """Add ``item``; when ``capacity`` wait, drop the oldest first (never blocks)."""
        if self._closed:
            self._count_drop()
            return
        items = self._items
        if items.qsize() >= self.capacity:
            self._make_room()
        items.put(item)

    def offer(self, item: T) -> bool:
        """Add ``item`` unless capacity + overflow wait (then refuse it); never blocks."""
        if self._closed or self._items.qsize() >= self._limit:
            self._refuse()
            return False
        self._items.put(item)
        return True

    def get(self, timeout_s: float | None = None) -> T | None:
        """The oldest item, waiting up to ``timeout_s`` (None: until one comes or close);
        None when the wait ends empty-handed or the queue is closed and drained."""
        try:
            item = self._items.get(timeout=timeout_s)
        except queue.Empty:
            return None
        if isinstance(item, _Closed):
            self._items.put(item)
            return None
        return item

    def drain(self, most: int | None = None) -> list[T]:
        """Up to ``most`` (None: all) waiting items, oldest first, without waiting."""
        out: list[T] = []
        items = self._items
        while most is None or len(out) < most:
            try:
                item = items.get_nowait()
            except queue.Empty:
                break
            if isinstance(item, _Closed):
                items.put(item)
                break
            out.append(item)
        return out

    def close(self) -> None:
        """Take (and count) nothing more from now on; takers get what waits, then None."""
        if not self._closed:
            self._closed = True
            self._items.put(_CLOSED)

    def _make_room(self) -> None:
        items = self._items
        try:
            oldest = items.get_nowait()
        except queue.Empty:  # the taker emptied it meanwhile
            return
        if isinstance(oldest, _Closed) or (self._keep is not None and self._keep(oldest)):
            items.put(oldest)  # goes round again: kept items are never dropped for room
            return
        self._count_drop()

    def _count_drop(self) -> None:
        with self._lock:
            self.dropped += 1

    def _refuse(self) -> None:
        with self._lock:
            self.refused += 1
