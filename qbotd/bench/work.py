"""The benchmark's work: the daemon's real tick, fed by the in-process plant, and a drain.

``daemon_work`` builds a ``qbotd.runtime.daemon.Daemon`` on the default gain table whose outputs
go to a bounded queue emptied by another thread, as telemetry's are.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable

from qbotd.runtime.records import TickRecord

__all__ = ["QUEUE_SIZE", "Drain", "Work", "daemon_work"]

QUEUE_SIZE = 256
Work = Callable[[float], None]


class Drain:
    """A consumer thread emptying the tick-record queue, as telemetry will in the daemon."""

    def __init__(self) -> None:
        self.queue: queue.Queue[TickRecord] = queue.Queue(maxsize=QUEUE_SIZE)
        self.dropped = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bench-drain", daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.queue.get(timeout=0.1)
            except queue.Empty:
                continue

    def put(self, record: TickRecord) -> None:
        try:
            self.queue.put_nowait(record)
        except queue.Full:
            self.dropped += 1

    def __enter__(self) -> Drain:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)


class DrainOutput:
    """The daemon's outputs in the benchmark: ticks to the drain queue, as telemetry takes them."""

    def __init__(self, drain: Drain) -> None:
        self._drain = drain

    def record_tick(self, rec: TickRecord) -> None:
        self._drain.put(rec)

    def record_event(self, ev: object) -> None:
        """Events are rare; not part of the measured work."""


def daemon_work(drain: Drain) -> Work:
    """The daemon's real per-tick work: ``Daemon.tick`` on the default gain table.

    Pose read, safety checks, run lifecycle, gain lookup, control law, limits, the command
    to the base and a TickRecord handed to a bounded queue drained by another thread. The
    base and pose source are the in-process plant (stepped by the elapsed time), so no
    serial or UDP latency is measured, only the loop and the work. A finished run restarts.
    """
    from drivers.hal import Pose2D
    from drivers.plant import DiffDrivePlant
    from drivers.plant_driver import PlantBase, PlantPoseSource
    from qbotd.config import Config
    from qbotd.control.modes import ACTIVE_MODES
    from qbotd.control.table_source import open_table
    from qbotd.runtime.daemon import Daemon, Request

    start = Pose2D(0.4, 0.0, math.pi / 2)
    plant = DiffDrivePlant(pose=start)
    now_s = time.monotonic()
    last_s = now_s

    def clock() -> float:
        return now_s

    daemon = Daemon(
        Config(),
        open_table("builtin:circle_r0.5_T9"),
        PlantBase(plant, clock),
        PlantPoseSource(plant, clock=clock),
        outputs=[DrainOutput(drain)],
    )

    def work(_t_s: float) -> None:
        nonlocal now_s, last_s
        now_s = time.monotonic()
        plant.step(now_s - last_s)
        last_s = now_s
        if daemon.mode not in ACTIVE_MODES:
            plant.reset(start)
            daemon.apply_now(Request("start"), now_s)
        daemon.tick(now_s)

    return work
