"""One Rerun recording of every robot: state and events from zenoh, written in batches.

``feed(key, payload)`` is the receiving side (zenoh's callback threads): it reads the robot
id and the kind from the key, counts the sample for that robot and puts the raw bytes in a
bounded drop-oldest queue (qbotd.runtime.dropqueue); nothing is decoded there. One writer
thread (``qbotd-fleet-recorder``) wakes once per ``flush_period_s``, drains the queue in
batches of at most ``MAX_BATCH``, decodes, groups by robot and sends each robot's states as
columns (qbotd.recording.fleet_columns), then flushes to the file. A robot is discovered by
its first sample: its static part is logged and the layout (the blueprint,
qbotd.recording.fleet_blueprint) is sent again with its column added.

Counting: ``received`` per robot and kind at the feed; ``written``, ``bad`` (payloads that
do not decode) and ``missed`` (gaps in a robot's ``seq``: lost before they reached us) by
the writer. Once closed (the queue drained), what was received and neither written nor
bad was dropped: ``dropped = received - written - bad``, per robot, and the sum equals
the queue's own count. Samples on keys that are not a robot's state or event are
``bad_keys``. A write failure (a full disk) ends writing; the rest is only counted.

The end: ``close`` stops the feed (under the lock that the feed counts under) before it
closes the queue, so every sample counted as received is in the queue ahead of the close
mark and is written. zenoh goes on calling a subscriber's callback for samples already on
their way after ``undeclare`` returns (seen: a lagging receive thread delivered them for
seconds); those are not part of the recording and are counted as ``after_close`` only.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import rerun as rr

from qbotd.recording.errors import RecordingError
from qbotd.recording.fleet_blueprint import make_fleet_blueprint
from qbotd.recording.fleet_columns import log_robot_static, send_events, send_states
from qbotd.recording.fleet_decode import UNDECODABLE, decode_event
from qbotd.recording.sinks import DISCONNECT_TIMEOUT_S, disconnect
from qbotd.runtime.dropqueue import DropOldestQueue
from qbotd.runtime.records import Event, TickState
from qbotd.telemetry import decode_state
from qbotd.telemetry.keys import robot_id_from_key

__all__ = ["FleetCounters", "FleetRecorder", "RobotCounters"]

logger = logging.getLogger(__name__)

DEFAULT_QUEUE: Final = 16384  # 2 s of 8 robots at 100 Hz, a few MB of payloads
DEFAULT_FLUSH_PERIOD_S: Final = 0.25
MAX_BATCH: Final = 2048
_KINDS: Final = {"state": 0, "event": 1}  # a key's last chunk, as the queue's items carry it


@dataclass(frozen=True, slots=True)
class RobotCounters:
    """One robot's figures: states/events received, written, bad (did not decode), missed
    (seq gaps: never reached us) and dropped (received, then dropped by the full queue)."""

    robot_id: str
    states: int
    events: int
    written_states: int
    written_events: int
    bad: int
    missed: int
    dropped: int


@dataclass(frozen=True, slots=True)
class FleetCounters:
    """Every robot's counters (in the order they appeared), the samples on keys of no robot,
    the queue's own drop count, the write failure, if any, and the samples that came after
    ``close`` (not recorded, not received)."""

    robots: tuple[RobotCounters, ...]
    bad_keys: int
    dropped: int
    failure: str | None
    after_close: int = 0


class _Tally:
    """One robot's counts: ``states``/``events`` are the feed's (under the recorder's lock),
    the rest the writer's."""

    __slots__ = ("bad", "events", "index", "last_seq", "missed", "states", "written_events",
                 "written_states")  # fmt: skip

    def __init__(self, index: int) -> None:
        self.index = index
        self.states = self.events = self.written_states = self.written_events = 0
        self.bad = self.missed = 0
        self.last_seq: int | None = None


class FleetRecorder:
    """Writes every robot's state and events to ``path`` (.rrd, overwritten).

    robots: record only these robot ids (None: every robot that appears). queue_size: the
    bound of the receive queue. flush_period_s: the longest time a sample waits before it
    reaches the file.
    """

    def __init__(
        self, path: Path, *, robots: frozenset[str] | None = None,
        queue_size: int = DEFAULT_QUEUE, flush_period_s: float = DEFAULT_FLUSH_PERIOD_S,
        application_id: str = "qbotd-fleet",
    ) -> None:  # fmt: skip
        if queue_size < 1:
            raise RecordingError("queue_size must be at least 1")
        if not 0.01 <= flush_period_s <= 5.0:
            raise RecordingError("flush_period_s must be within [0.01, 5] s")
        self.path = path
        self.flush_period_s = flush_period_s
        self._robots = robots
        self._app_id = application_id
        # feed (zenoh's threads) puts, the writer drains; closed by close() or a failure
        self._queue: DropOldestQueue[tuple[str, int, bytes]] = DropOldestQueue(queue_size)
        self._lock = threading.Lock()  # guards _tallies' membership, the received counts
        self._tallies: dict[str, _Tally] = {}
        self._bad_keys = 0  # under _lock
        self._feeding = True  # under _lock: set False once, by close()
        self._after_close = 0  # under _lock
        self._shown: list[str] = []  # robots in the layout: the writer's
        self._stream: rr.RecordingStream | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.failure: BaseException | None = None  # set once by the writer

    # -- lifecycle -------------------------------------------------------------------------

    def open(self) -> None:
        """Open the file and send the (empty) layout. Idempotent."""
        if self._stream is not None:
            return
        stream = rr.RecordingStream(self._app_id)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            stream.set_sinks(rr.FileSink(self.path), default_blueprint=make_fleet_blueprint([]))
            stream.send_recording_name("qbotctl record")
            stream.flush(timeout_sec=5.0)
        except (RuntimeError, OSError) as exc:
            disconnect(stream)
            raise RecordingError(f"cannot record to {self.path}: {exc}") from exc
        self._stream = stream

    def start(self) -> None:
        """Open unless open, and start the writer thread."""
        self.open()
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="qbotd-fleet-recorder",
                                            daemon=True)  # fmt: skip
            self._thread.start()

    def close(self, *, timeout_s: float = DISCONNECT_TIMEOUT_S) -> FleetCounters:
        """Stop taking samples, write what waits, flush and close the file; the counters.
        Stop the subscriptions first: samples fed after this are only counted as
        ``after_close``."""
        with self._lock:  # no feed is between its count and its put now
            self._feeding = False
        self._queue.close()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                logger.error("the fleet recorder did not finish within %.1f s", timeout_s)
        stream, self._stream = self._stream, None
        if stream is not None:
            if self._thread is None or not self._thread.is_alive():
                self._write_pending(stream)  # the writer's job, once it ended
            disconnect(stream, timeout_s)
        return self.counters()

    def __enter__(self) -> FleetRecorder:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # -- the receiving side (any thread; never blocks) -------------------------------------

    def feed(self, key: str, payload: bytes) -> None:
        """One sample from zenoh: ``qbot/<id>/state`` or ``qbot/<id>/event``."""
        robot = robot_id_from_key(key)
        parts = key.split("/")
        kind = _KINDS.get(parts[-1], -1)
        if robot is None or kind < 0 or len(parts) != 3:
            with self._lock:
                self._bad_keys += 1
            return
        if self._robots is not None and robot not in self._robots:
            return
        with self._lock:  # the count and the put, atomic against close()
            if not self._feeding:
                self._after_close += 1
                return
            tally = self._tallies.get(robot)
            if tally is None:
                tally = self._tallies[robot] = _Tally(len(self._tallies))
            if kind == 0:
                tally.states += 1
            else:
                tally.events += 1
            self._queue.put((robot, kind, payload))  # never blocks

    # -- counters --------------------------------------------------------------------------

    def counters(self) -> FleetCounters:
        """The counters now (``dropped`` per robot is exact once closed)."""
        with self._lock:
            tallies = list(self._tallies.items())
            bad_keys, after_close = self._bad_keys, self._after_close
        robots = tuple(
            RobotCounters(robot, t.states, t.events, t.written_states, t.written_events, t.bad,
                          t.missed, dropped=t.states + t.events - t.written_states
                          - t.written_events - t.bad)
            for robot, t in tallies
        )  # fmt: skip
        failure = None if self.failure is None else str(self.failure)
        return FleetCounters(robots, bad_keys, self._queue.dropped, failure, after_close)

    # -- the writer ------------------------------------------------------------------------

    def _run(self) -> None:
        stream = self._stream
        if stream is None:
            return
        while not self._stop.wait(self.flush_period_s):
            self._write_pending(stream)
        self._write_pending(stream)

    def _write_pending(self, stream: rr.RecordingStream) -> None:
        if self.failure is not None:
            self._queue.drain()  # counted as received, neither written nor bad: dropped
            return
        try:
            while batch := self._queue.drain(MAX_BATCH):
                self._send(stream, batch)
            stream.flush(timeout_sec=2.0)
        except Exception as exc:  # a rerun failure ends the recording, not the program
            self.failure = exc
            self._queue.close()
            logger.error("recording to %s stopped: %s", self.path, exc)

    def _send(self, stream: rr.RecordingStream, batch: list[tuple[str, int, bytes]]) -> None:
        states: dict[str, list[TickState]] = {}
        events: dict[str, list[Event]] = {}
        with self._lock:
            tallies = dict(self._tallies)
        for robot, kind, payload in batch:
            tally = tallies[robot]
            try:
                if kind == 0:
                    state = decode_state(payload)
                    if tally.last_seq is not None and state.seq > tally.last_seq + 1:
                        tally.missed += state.seq - tally.last_seq - 1
                    tally.last_seq = state.seq
                    states.setdefault(robot, []).append(state)
                else:
                    events.setdefault(robot, []).append(decode_event(payload))
            except UNDECODABLE:
                tally.bad += 1
        for robot in sorted(states.keys() | events.keys(), key=lambda r: tallies[r].index):
            if robot not in self._shown:
                self._show(stream, robot, tallies[robot].index)
            if robot in states:
                send_states(stream, robot, states[robot])
                tallies[robot].written_states += len(states[robot])
            if robot in events:
                send_events(stream, robot, events[robot])
                tallies[robot].written_events += len(events[robot])

    def _show(self, stream: rr.RecordingStream, robot: str, index: int) -> None:
        """A new robot: its static part, and the layout with its column added."""
        self._shown.append(robot)
        log_robot_static(stream, robot, index)
        stream.send_blueprint(make_fleet_blueprint(self._shown))
        logger.info("recording robot %s", robot)
