"""Requests from other threads to the loop thread: each one is applied or cancelled, never both.

A caller (a zenoh command worker, a signal handler) submits a :class:`Request` and waits for
the loop thread to apply it at the start of a tick. A request the caller stopped waiting for
is cancelled, not run later; a stop is applied before anything queued with it and cancels
every start that arrived before it ("a stop came first").

Ownership: a :class:`_Slot`'s ``state`` and ``result`` are guarded by the slot's own lock;
whichever side (loop thread claiming it, or the caller timing out) moves it out of QUEUED
first decides its fate. The queue and the stop generation belong to :class:`RequestQueue`
(its lock guards the generation; the SimpleQueue is thread-safe on its own).
"""

from __future__ import annotations

import enum
import queue
import threading
from dataclasses import dataclass
from typing import Final

from gains import GainTable

__all__ = ["CANCELLED_BY_STOP", "CANCELLED_SHUTDOWN", "TIMED_OUT", "Request", "RequestQueue"]

CANCELLED_BY_STOP: Final = "cancelled: a stop came first; not applied"
TIMED_OUT: Final = "timed out and cancelled; not applied (is the control loop running?)"
CANCELLED_SHUTDOWN: Final = "cancelled: the daemon is shutting down; not applied"
# How long a caller whose wait ran out still waits for a request the loop thread is applying
# at that very moment (applying takes well under a millisecond: no I/O on the loop thread).
_APPLYING_WAIT_S: Final = 1.0


@dataclass(frozen=True)
class Request:
    """A command for the loop thread: start (optionally with a table), stop, or load a table.

    stop_generation: for a start, :meth:`RequestQueue.stop_generation` when the command
    arrived; a stop submitted after that cancels it. None: not tied to any arrival.
    start_at_wall_s: for a start, the wall-clock instant trajectory time 0 begins at
    (qbotd.runtime.start_at); None: at once.
    """

    verb: str
    table: GainTable | None = None
    table_name: str | None = None
    check_gate: bool = True
    expected_x0: tuple[float, float, float] | None = None
    reason: str = ""
    stop_generation: int | None = None
    start_at_wall_s: float | None = None


class _State(enum.Enum):
    QUEUED = "queued"
    APPLYING = "applying"
    DONE = "done"
    CANCELLED = "cancelled"


class _Slot:
    """One submitted request and its outcome (see the module docstring for who owns what)."""

    __slots__ = ("_lock", "_state", "done", "request", "result")

    def __init__(self, request: Request) -> None:
        self.request = request
        self.done = threading.Event()
        self.result: str | None = None
        self._lock = threading.Lock()
        self._state = _State.QUEUED

    def claim(self) -> bool:
        """Loop thread: QUEUED -> APPLYING; False if the caller already cancelled it."""
        with self._lock:
            if self._state is not _State.QUEUED:
                return False
            self._state = _State.APPLYING
            return True

    def finish(self, result: str | None) -> None:
        """Loop thread: APPLYING -> DONE with the refusal (None: applied)."""
        with self._lock:
            self.result = result
            self._state = _State.DONE
        self.done.set()

    def cancel(self, reason: str) -> bool:
        """Any thread: QUEUED -> CANCELLED with ``reason``; False if the loop claimed it first."""
        with self._lock:
            if self._state is not _State.QUEUED:
                return False
            self._state = _State.CANCELLED
            self.result = reason
        self.done.set()
        return True


class RequestQueue:
    """The loop thread's inbox."""

    def __init__(self) -> None:
        self._slots: queue.SimpleQueue[_Slot] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._stop_generation = 0

    def stop_generation(self) -> int:
        """How many stops have been submitted (or announced) so far."""
        with self._lock:
            return self._stop_generation

    def note_stop(self) -> None:
        """A stop has arrived: every start stamped before now is stale."""
        with self._lock:
            self._stop_generation += 1

    def submit(self, request: Request, timeout_s: float) -> str | None:
        """Queue ``request`` and wait up to ``timeout_s``: None if applied, else what happened."""
        if request.verb == "stop":
            self.note_stop()
        slot = _Slot(request)
        self._slots.put(slot)
        if slot.done.wait(max(timeout_s, 0.0)):
            return slot.result
        if slot.cancel(TIMED_OUT):
            return TIMED_OUT
        # The loop thread claimed it just now: its outcome is the answer.
        slot.done.wait(_APPLYING_WAIT_S)
        return slot.result

    def take(self) -> list[_Slot]:
        """Loop thread: the claimed slots to apply now, stops first; stale starts, and every
        start queued together with a stop, are cancelled here."""
        if self._slots.empty():  # the usual tick: nothing queued (lock-free for SimpleQueue)
            return []
        pending: list[_Slot] = []
        while True:
            try:
                pending.append(self._slots.get_nowait())
            except queue.Empty:
                break
        stops = [s for s in pending if s.request.verb == "stop"]
        others = [s for s in pending if s.request.verb != "stop"]
        generation = self.stop_generation()
        taken = [s for s in stops if s.claim()]
        for slot in others:
            request = slot.request
            stale = bool(stops) or is_stale(request, generation)
            if request.verb == "start" and stale and slot.cancel(CANCELLED_BY_STOP):
                continue
            if slot.claim():
                taken.append(slot)
        return taken

    def cancel_all(self, reason: str = CANCELLED_SHUTDOWN) -> int:
        """Cancel everything still queued (shutdown: the loop will not run again)."""
        count = 0
        while True:
            try:
                slot = self._slots.get_nowait()
            except queue.Empty:
                return count
            count += slot.cancel(reason)


def is_stale(request: Request, generation: int) -> bool:
    """Whether a request was stamped before the latest stop (``generation``)."""
    return request.stop_generation is not None and request.stop_generation < generation
