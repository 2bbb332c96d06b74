"""The service's own event outputs: the process's event log, and events from other threads.

The loop thread hands every event to every output (``Daemon.outputs``). A few events start
elsewhere (``recording_failed``, on the recordings thread); :func:`forward_event` hands
those to the other outputs, which all accept events from any thread.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any

from qbotd.recording.run import RunRecordings
from qbotd.runtime.records import Event, TickRecord

__all__ = ["EventLog", "forward_event"]


class EventLog:
    """Keeps the events of the process (bounded) for the summary's fault list.

    Written by the loop thread and the recordings thread (recording_failed), hence the lock.
    """

    def __init__(self) -> None:
        self.events: list[Event] = []
        self._lock = threading.Lock()

    def record_tick(self, rec: TickRecord) -> None:
        """Ticks are not kept."""

    def record_event(self, ev: Event) -> None:
        """Keep the first 1000 events."""
        with self._lock:
            if len(self.events) < 1000:
                self.events.append(ev)


def forward_event(ev: Event, outputs: Sequence[Any]) -> None:
    """Hand an event from the recordings thread to every output but the recordings."""
    for output in outputs:
        if not isinstance(output, RunRecordings):
            output.record_event(ev)
