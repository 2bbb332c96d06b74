"""The other robots' positions, from their ``qbot/<id>/state`` on zenoh: the neighbour table.

:func:`watch_neighbours` subscribes on the daemon's own telemetry session (samples from other
sessions only; our own id is ignored too) when ``[safety] separation_m`` is above 0. The
loop's :class:`qbotd.control.separation.SeparationGuard` reads the table.

Ownership: zenoh's threads write the table, each sample under ``_lock`` by building a new
mapping and swapping the reference (so two samples at once cannot lose one); the loop thread
reads ``snapshot()`` without the lock: one reference load, a mapping nobody changes again.
Entries older than twice ``neighbour_timeout_s`` are dropped when the next sample arrives (the
guard forgets a neighbour at the timeout itself, and says so once).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from typing import Final

import zenoh

from qbotd.config import Config
from qbotd.control.separation import Neighbour
from qbotd.telemetry.errors import TelemetryError
from qbotd.telemetry.keys import ROOT, robot_id_from_key
from qbotd.telemetry.publisher import Telemetry
from qbotd.telemetry.schema import decode_state

__all__ = ["ALL_STATE", "NeighbourTable", "watch_neighbours"]

logger = logging.getLogger(__name__)

ALL_STATE: Final = f"{ROOT}/*/state"


class NeighbourTable:
    """The newest position of every other robot heard; ``snapshot()`` for the loop thread.

    own_id: our robot id (its samples are ignored); timeout_s: ``neighbour_timeout_s``;
    clock: when a sample was heard (monotonic, the loop's clock).
    """

    def __init__(
        self, own_id: str, timeout_s: float, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self._own_id = own_id
        self._keep_s = 2.0 * timeout_s
        self._clock = clock
        self._lock = threading.Lock()
        self._table: Mapping[str, Neighbour] = {}  # replaced whole under _lock, never edited
        self.rejected = 0  # samples that did not decode or held no finite position (_lock)

    def snapshot(self) -> Mapping[str, Neighbour]:
        """The table now (any thread; never changed after it is handed out)."""
        return self._table

    def on_sample(self, sample: zenoh.Sample) -> None:
        """Zenoh's callback: a state sample of some robot."""
        robot_id = robot_id_from_key(str(sample.key_expr))
        if robot_id is None or robot_id == self._own_id:
            return
        try:
            state = decode_state(sample.payload.to_bytes())
        except TelemetryError:
            state = None
        if state is None or not (math.isfinite(state.pose[0]) and math.isfinite(state.pose[1])):
            with self._lock:
                self.rejected += 1
            return
        self.put(Neighbour(robot_id, state.pose[0], state.pose[1], self._clock()))

    def put(self, neighbour: Neighbour) -> None:
        """Record one neighbour's position (any thread)."""
        with self._lock:
            now_s = neighbour.heard_s
            table = {k: n for k, n in self._table.items() if now_s - n.heard_s <= self._keep_s}
            if neighbour.robot_id not in table:
                logger.info("neighbour %s heard", neighbour.robot_id)
            table[neighbour.robot_id] = neighbour
            self._table = table


def watch_neighbours(telemetry: Telemetry, config: Config) -> NeighbourTable | None:
    """Subscribe to every robot's state on the telemetry session (None: separation is off)."""
    safety = config.safety
    if safety.separation_m <= 0.0:
        return None
    table = NeighbourTable(config.daemon.robot_id, safety.neighbour_timeout_s)
    telemetry.subscribe_remote(ALL_STATE, table.on_sample)
    return table
