"""Telemetry: publishes ticks and events on zenoh, serves status and commands.

The loop calls publish_tick/publish_event; how they reach zenoh (put on the loop thread, or
a bounded queue and a thread) is :mod:`qbotd.telemetry.statepub`'s. The state publisher
uses congestion control DROP, so a slow subscriber costs samples, never time. Commands other
than ``stop`` are admitted through a token bucket (:mod:`qbotd.telemetry.ratelimit`): the
excess is answered "rate limited" at once, before its payload is even read, and counted.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import zenoh

from qbotd.config.words import StatePublish, words_of
from qbotd.runtime.records import Event, TickRecord
from qbotd.telemetry.commands import (
    AsyncCommandHandler,
    CommandHandler,
    CommandReply,
    encode_reply,
)
from qbotd.telemetry.config import ZenohSettings, make_zenoh_config
from qbotd.telemetry.diagnose import connected, endpoints_of, open_session
from qbotd.telemetry.dispatch import CommandDispatcher
from qbotd.telemetry.errors import RobotIdTakenError, TelemetryConfigError, TelemetryError
from qbotd.telemetry.keys import DEFAULT_ROBOT_ID, RobotKeys
from qbotd.telemetry.ratelimit import TokenBucket
from qbotd.telemetry.schema import Status, encode_status
from qbotd.telemetry.statepub import StatePublisher, make_state_publisher

__all__ = ["Telemetry", "TelemetryCounters"]

logger = logging.getLogger(__name__)

DEFAULT_TICK_QUEUE: Final = 256
DEFAULT_COMMAND_RATE_HZ: Final = 20.0
DEFAULT_COMMAND_BURST: Final = 10
RATE_LIMITED: Final = "rate limited"
_ID_POLL_S: Final = 0.05


@dataclass(frozen=True, slots=True)
class TelemetryCounters:
    """published_*: samples handed to zenoh; dropped_*: discarded because the queue was full;
    errors: puts zenoh refused; commands_received: every command query, commands_rate_limited
    among them refused by the token bucket, the rest see DispatchCounters; status_queries:
    answered."""

    published_ticks: int
    published_events: int
    dropped_ticks: int
    dropped_events: int
    errors: int
    commands_received: int
    commands_rejected: int
    commands_handled: int
    commands_rate_limited: int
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
    None refuses every command. state_publish: "loop" (put on the caller's thread) or
    "thread" (a queue of tick_queue ticks, drop-oldest, and a thread). command_rate_hz,
    command_burst: the token bucket every command but ``stop`` passes.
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
        state_publish: StatePublish = "loop",
        command_rate_hz: float = DEFAULT_COMMAND_RATE_HZ,
        command_burst: int = DEFAULT_COMMAND_BURST,
    ) -> None:
        if tick_queue < 1:
            raise TelemetryConfigError("tick_queue must be at least 1")
        if state_publish not in words_of(StatePublish):
            raise TelemetryConfigError(f"state_publish must be loop or thread: {state_publish!r}")
        self.keys = RobotKeys(robot_id)
        self._id_check_s = id_check_s
        self._settings = settings or ZenohSettings()
        self._status_provider = status_provider
        self._dispatcher = CommandDispatcher(self.keys, command_handler)
        self._out: StatePublisher = make_state_publisher(state_publish, tick_queue)
        self.state_publish = state_publish
        self._bucket = TokenBucket(command_rate_hz, command_burst)
        self._stop_key = self.keys.cmd("stop")
        self._session: zenoh.Session | None = None
        self._declared: list[Any] = []
        self._status_queries = 0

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
        self._out.start(self._state_pub, self._event_pub)
        logger.info("telemetry up on %s", keys.base)

    def close(self, *, drain_timeout_s: float = 1.0) -> None:
        """Publish what is queued (up to drain_timeout_s), undeclare, close the session."""
        if self._session is None:
            return
        self._out.close(drain_timeout_s)
        for entity in reversed(self._declared):
            try:
                entity.undeclare()
            except zenoh.ZError as exc:
                logger.warning("undeclare failed: %s", exc)
        self._declared = []
        self._session.close()  # type: ignore[no-untyped-call]
        self._session = None

    def subscribe_remote(self, key: str, on_sample: Callable[[zenoh.Sample], None]) -> None:
        """Subscribe, on the telemetry session, to samples of ``key`` from other sessions
        (called on zenoh's threads; undeclared by ``close``)."""
        if self._session is None:
            raise TelemetryError("telemetry not started")
        sub = self._session.declare_subscriber(key, on_sample, allowed_origin=zenoh.Locality.REMOTE)
        self._declared.append(sub)

    def __enter__(self) -> Telemetry:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # -- loop side (never blocks) ----------------------------------------------------------

    def publish_tick(self, rec: TickRecord) -> None:
        """Publish one tick (state_publish "loop": now, on this thread; else queued)."""
        self._out.publish_tick(rec)

    def publish_event(self, ev: Event) -> None:
        """Publish one event (any thread)."""
        self._out.publish_event(ev)

    def counters(self) -> TelemetryCounters:
        d, out, limited = self._dispatcher.counters(), self._out, self._bucket.refused
        return TelemetryCounters(
            published_ticks=out.published_ticks,
            published_events=out.published_events,
            dropped_ticks=out.dropped_ticks,
            dropped_events=out.dropped_events,
            errors=out.errors,
            commands_received=d.received + limited,
            commands_rejected=d.rejected,
            commands_handled=d.handled,
            commands_rate_limited=limited,
            status_queries=self._status_queries,
        )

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
        if key != self._stop_key and not self._bucket.take():
            # Before the payload is read: a flood costs one token check and one small reply.
            verb = key.rsplit("/", 1)[-1]
            self._reply(query, key, encode_reply(CommandReply.refused(RATE_LIMITED), verb=verb))
            return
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
