"""The loop's drop-oldest hand-off (qbotd/runtime/dropqueue.py): bound, order, counts, waits."""

from __future__ import annotations

import threading
import time

import pytest

from qbotd.runtime.dropqueue import DropOldestQueue


def test_the_capacity_holds_and_the_oldest_go_first() -> None:
    q: DropOldestQueue[int] = DropOldestQueue(3)
    for i in range(7):
        q.put(i)
    assert len(q) == 3 and q.dropped == 4 and q.refused == 0
    assert q.drain() == [4, 5, 6]
    assert len(q) == 0 and q.drain() == []


def test_drain_takes_at_most_what_it_is_asked_in_order() -> None:
    q: DropOldestQueue[int] = DropOldestQueue(10)
    for i in range(5):
        q.put(i)
    assert q.drain(2) == [0, 1]
    assert q.drain(10) == [2, 3, 4]
    assert q.dropped == 0


def test_kept_items_are_never_dropped_for_room() -> None:
    q: DropOldestQueue[int | str] = DropOldestQueue(2, keep=lambda item: isinstance(item, str))
    q.put("start")
    q.put(1)
    q.put(2)  # room: "start" is kept (to the back), 1 cannot be reached this time
    q.put(3)  # room: 1 is dropped
    items = q.drain()
    assert "start" in items and 1 not in items and q.dropped == 1
    assert [i for i in items if not isinstance(i, str)] == [2, 3]


def test_offer_takes_up_to_the_overflow_then_refuses() -> None:
    q: DropOldestQueue[int] = DropOldestQueue(2, overflow=1)
    assert all(q.offer(i) for i in range(3))
    assert not q.offer(3)
    assert q.refused == 1 and q.dropped == 0 and q.drain() == [0, 1, 2]


def test_get_waits_no_longer_than_asked() -> None:
    q: DropOldestQueue[int] = DropOldestQueue(4)
    started = time.monotonic()
    assert q.get(timeout_s=0.05) is None
    assert 0.04 <= time.monotonic() - started < 1.0
    q.put(7)
    assert q.get(timeout_s=0.05) == 7


def test_get_wakes_for_an_item_from_another_thread() -> None:
    q: DropOldestQueue[int] = DropOldestQueue(4)
    got: list[int | None] = []
    taker = threading.Thread(target=lambda: got.append(q.get(timeout_s=5.0)))
    taker.start()
    q.put(42)
    taker.join(timeout=5.0)
    assert got == [42]


def test_close_delivers_what_waits_then_none_and_counts_later_puts() -> None:
    q: DropOldestQueue[int] = DropOldestQueue(4)
    q.put(1)
    q.put(2)
    q.close()
    q.put(3)
    assert not q.offer(4)
    assert q.closed and q.dropped == 1 and q.refused == 1
    assert q.get(timeout_s=1.0) == 1
    assert q.drain() == [2]
    assert q.get(timeout_s=1.0) is None and q.get() is None  # the mark stays: no wait
    q.close()  # again: nothing changes
    assert q.drain() == []


def test_close_wakes_a_waiting_taker() -> None:
    q: DropOldestQueue[int] = DropOldestQueue(4)
    got: list[int | None] = [0]
    taker = threading.Thread(target=lambda: got.__setitem__(0, q.get()))
    taker.start()
    q.close()
    taker.join(timeout=5.0)
    assert not taker.is_alive() and got == [None]


@pytest.mark.parametrize(("capacity", "overflow"), [(0, 0), (1, -1)])
def test_a_bad_bound_is_refused(capacity: int, overflow: int) -> None:
    with pytest.raises(ValueError, match="must be"):
        DropOldestQueue(capacity, overflow=overflow)
