"""The daemon's door for other threads: requests queued for the loop thread to apply.

Zenoh queryables, signal handlers and the CLI submit; the loop thread takes and applies
them at the start of its next tick (``apply_requests``), so the run state has one owner.
"""

from __future__ import annotations

from qbotd.runtime.command_queue import CANCELLED_SHUTDOWN, Request, RequestQueue

__all__ = ["RequestPort"]


class RequestPort:
    """Base of :class:`qbotd.runtime.daemon.Daemon`: the queue and its thread-safe calls."""

    def __init__(self) -> None:
        # Thread-safe on its own; only the loop thread takes from it
        # (see qbotd.runtime.command_queue).
        self._requests = RequestQueue()

    def submit(self, request: Request, *, timeout_s: float = 2.0) -> str | None:
        """Queue a request for the loop thread and wait up to ``timeout_s``.

        None: applied. Otherwise what happened: a refusal, or (and then it never runs)
        "timed out and cancelled", "cancelled: a stop came first".
        """
        return self._requests.submit(request, timeout_s)

    def stop_generation(self) -> int:
        """Stamp for a start arriving now (Request.stop_generation); later stops cancel it."""
        return self._requests.stop_generation()

    def note_stop(self) -> None:
        """A stop has arrived (it is on its way to submit): cancel every start stamped before."""
        self._requests.note_stop()

    def cancel_pending(self, reason: str = CANCELLED_SHUTDOWN) -> int:
        """Cancel every queued request (when the loop will not tick again); how many."""
        return self._requests.cancel_all(reason)

    def apply_now(self, request: Request, now_s: float) -> str | None:
        """Apply a request immediately; only from the loop thread (or with no loop at all)."""
        return self._apply(request, now_s)

    def apply_requests(self, now_s: float) -> None:
        """Apply what is queued (loop thread): stops first; stale starts already cancelled."""
        for slot in self._requests.take():
            result: str | None = "internal error"
            try:
                result = self._apply(slot.request, now_s)
            finally:
                slot.finish(result)

    def _apply(self, request: Request, now_s: float) -> str | None:
        raise NotImplementedError  # pragma: no cover - the daemon applies
