"""Telemetry: publishes ticks and events on zenoh from its own thread, serves status and commands.

The loop calls publish_tick/publish_event, which only append to a bounded queue (the oldest
entry is dropped and counted when it is full); a publisher thread encodes and puts. The state
publisher uses congestion control DROP, so a slow subscriber costs samples, never time.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import zenoh

from qbotd.records import Event, TickRecord
from qbotd.telemetry.commands import AsyncCommandHandler, CommandHandler
from qbotd.telemetry.config import ZenohSettings, make_zenoh_config
from qbotd.telemetry.diagnose import connected, endpoints_of, open_session
from qbotd.telemetry.dispatch import CommandDispatcher
from qbotd.telemetry.errors import RobotIdTakenError, TelemetryConfigError, TelemetryError
from qbotd.telemetry.keys import DEFAULT_ROBOT_ID, RobotKeys
from qbotd.telemetry.schema import Status, encode_event, encode_status, encode_tick

__all__ = ["Telemetry", "TelemetryCounters"]

logger = logging.getLogger(__name__)

DEFAULT_TICK_QUEUE: Final = 256
EVENT_QUEUE: Final = 128
_IDLE_WAIT_S: Final = 0.1
_ID_POLL_S: Final = 0.05


@dataclass(frozen=True, slots=True)
class TelemetryCounters:
    """published_*: samples handed to zenoh; dropped_*: discarded because the queue was full;
    errors: puts zenoh refused; commands_*: see DispatchCounters; status_queries: answered."""

    published_ticks: int
    published_events: int
    dropped_ticks: int
    dropped_events: int
    errors: int
    commands_received: int
    commands_rejected: int
    commands_handled: int
    status_queries: int

    def as_dict(self) -> dict[str, int]:
        return {name: getattr(self, name) for name in self.__slots__}


def _id_taken(session: zenoh.Session, alive_key: str, timeout_s: float, *, peers: bool) -> bool:
    """Whether another session holds the liveliness token ``alive_key``. With connect
    endpoints (peers=True) it keeps looking for timeout_s: the connection and the other
    side's declarations may still be on their way; without, one query answers."""
    deadline = time.monotonic() + timeout_s
    while True:
        remaining_s = max(deadline - time.monotonic(), 0.01)
        if connected(session) or not peers:
            replies = session.liveliness().get(alive_key, timeout=remaining_s)
            if any(reply.ok is not None for reply in replies):
                return True
        if not peers or time.monotonic() >= deadline:
            return False
        time.sleep(_ID_POLL_S)


class Telemetry:
    """The daemon's zenoh face: state/event publishers, status and command queryables, liveliness.

    settings: how to open the session (embedded default: peer, listen on tcp/127.0.0.1:7447).
    robot_id: the ``<id>`` chunk of every key. status_provider: called on each status query
    (from a zenoh thread; it must be thread-safe and quick). command_handler: the daemon;
    None refuses every command. tick_queue: bound of the tick queue (drop-oldest).
    """

    def __init__(
        self,
        *,
        settings: ZenohSettings | None = None,
        robot_id: str = DEFAULT_ROBOT_ID,
        status_provider: Callable[[], Status] | None = None,
        command_handler: CommandHandler | AsyncCommandHandler | None = None,
        tick_queue: int = DEFAULT_TICK_QUEUE,
        id_check_s: float = 0.5,
    ) -> None:
        if tick_queue < 1:
            raise TelemetryConfigError("tick_queue must be at least 1")
        self.keys = RobotKeys(robot_id)
        self._id_check_s = id_check_s
        self._settings = settings or ZenohSettings()
        self._status_provider = status_provider
        self._dispatcher = CommandDispatcher(self.keys, command_handler)
        self._ticks: collections.deque[TickRecord] = collections.deque(maxlen=tick_queue)
        self._events: collections.deque[Event] = collections.deque(maxlen=EVENT_QUEUE)
        self._qlock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._session: zenoh.Session | None = None
        self._declared: list[Any] = []
        self._published_ticks = self._published_events = 0
        self._dropped_ticks = self._dropped_events = self._errors = self._status_queries = 0

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> None:
        """Open the session, declare everything, start the publisher thread."""
        if self._session is not None:
            raise TelemetryError("telemetry already started")
        config = make_zenoh_config(self._settings)
        session = open_session(config)
        keys = self.keys
        peers = bool(endpoints_of(config, "connect"))
        if self._id_check_s > 0.0 and _id_taken(session, keys.alive, self._id_check_s, peers=peers):
            session.close()  # type: ignore[no-untyped-call]
            raise RobotIdTakenError(
                f"robot id {keys.robot_id!r} is already served on this zenoh network (its "
                f"liveliness token {keys.alive} answered); refusing to serve it twice: set "
                "another [daemon] robot_id, or stop the other daemon"
            )
        self._session = session
        self._state_pub = session.declare_publisher(
            keys.state,
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.DATA,
            express=True,
        )
        self._event_pub = session.declare_publisher(
            keys.event,
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.DATA_HIGH,
        )
        self._declared = [
            self._state_pub,
            self._event_pub,
            session.declare_queryable(keys.status, self._on_status),
            session.declare_queryable(keys.cmd_all, self._on_command),
            session.liveliness().declare_token(keys.alive),
        ]
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="qbotd-telemetry", daemon=True)
        self._thread.start()
        logger.info("telemetry up on %s", keys.base)

    def close(self, *, drain_timeout_s: float = 1.0) -> None:
        """Publish what is queued (up to drain_timeout_s), undeclare, close the session."""
        if self._session is None:
            return
        deadline = time.monotonic() + drain_timeout_s
        while (self._ticks or self._events) and time.monotonic() < deadline:
            self._wake.set()
            time.sleep(0.005)
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=0.2)  # daemon thread: a put stuck in zenoh cannot hold exit
        for entity in reversed(self._declared):
            try:
                entity.undeclare()
            except zenoh.ZError as exc:
                logger.warning("undeclare failed: %s", exc)
        self._declared = []
        self._session.close()  # type: ignore[no-untyped-call]
        self._session = None

    def __enter__(self) -> Telemetry:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # -- loop side (never blocks) ----------------------------------------------------------

    def publish_tick(self, rec: TickRecord) -> None:
        """Queue one tick for publication; drops (and counts) the oldest when full."""
        with self._qlock:
            if len(self._ticks) == self._ticks.maxlen:
                self._dropped_ticks += 1
            self._ticks.append(rec)
        self._wake.set()

    def publish_event(self, ev: Event) -> None:
        """Queue one event for publication; drops (and counts) the oldest when full."""
        with self._qlock:
            if len(self._events) == self._events.maxlen:
                self._dropped_events += 1
            self._events.append(ev)
        self._wake.set()

    def counters(self) -> TelemetryCounters:
        d = self._dispatcher.counters()
        return TelemetryCounters(
            published_ticks=self._published_ticks,
            published_events=self._published_events,
            dropped_ticks=self._dropped_ticks,
            dropped_events=self._dropped_events,
            errors=self._errors,
            commands_received=d.received,
            commands_rejected=d.rejected,
            commands_handled=d.handled,
            status_queries=self._status_queries,
        )

    # -- publisher thread ------------------------------------------------------------------

    def _next(self) -> Event | TickRecord | None:
        with self._qlock:
            if self._events:
                return self._events.popleft()
            if self._ticks:
                return self._ticks.popleft()
            self._wake.clear()
            return None

    def _run(self) -> None:
        while not self._stop.is_set():
            item = self._next()
            if item is None:
                self._wake.wait(_IDLE_WAIT_S)
                continue
            try:
                if isinstance(item, TickRecord):
                    self._state_pub.put(encode_tick(item))
                    self._published_ticks += 1
                else:
                    self._event_pub.put(encode_event(item))
                    self._published_events += 1
            except (zenoh.ZError, TypeError, ValueError) as exc:
                self._errors += 1
                logger.warning("telemetry put failed: %s", exc)

    # -- zenoh callbacks (zenoh threads) ---------------------------------------------------

    def _on_status(self, query: zenoh.Query) -> None:
        self._status_queries += 1
        try:
            status = self._status_provider() if self._status_provider else Status(mode="unknown")
            payload = encode_status(
                status, robot_id=self.keys.robot_id, telemetry=self.counters().as_dict()
            )
        except Exception as exc:  # the provider is the daemon's code; report, don't crash zenoh
            logger.exception("status provider failed")
            query.reply_err(f"status unavailable: {type(exc).__name__}: {exc}".encode())
            return
        query.reply(self.keys.status, payload)

    def _on_command(self, query: zenoh.Query) -> None:
        # Never waits for the daemon: an async handler answers later from its own thread.
        key = str(query.key_expr)
        raw = query.payload
        payload = raw.to_bytes() if raw is not None else b""
        self._dispatcher.submit(key, payload, lambda reply: self._reply(query, key, reply))

    def _reply(self, query: zenoh.Query, key: str, reply: bytes) -> None:
        try:
            query.reply(key, reply)
        except zenoh.ZError:
            # A wildcard query key is not a valid reply key; answer on a concrete one.
            try:
                query.reply(self.keys.cmd("invalid"), reply)
            except zenoh.ZError as exc:
                logger.info("cannot reply to command query on %s: %s", key[:80], exc)
        finally:
            query.drop()  # type: ignore[no-untyped-call]  # final now, not when Python frees it
