"""Turn one command query (key, payload bytes) into one reply payload; no zenoh in here.

A synchronous CommandHandler is called under a lock, one command at a time, on the calling
(zenoh) thread. An AsyncCommandHandler only gets the validated command and a ``respond``
callback: the zenoh thread never waits for the daemon, so a slow or stuck command cannot hold
up the queries behind it (a stop, a status).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass

from qbotd.telemetry.commands import (
    AsyncCommandHandler,
    Command,
    CommandHandler,
    CommandReply,
    encode_reply,
    parse_command,
)
from qbotd.telemetry.errors import CommandError
from qbotd.telemetry.keys import RobotKeys

__all__ = ["CommandDispatcher", "DispatchCounters"]

logger = logging.getLogger(__name__)

_WILDCARDS = ("*", "$", "?", "#")


@dataclass(frozen=True, slots=True)
class DispatchCounters:
    """received: queries seen; rejected: failed validation (handler not called);
    handled: passed to the handler; failed: the handler raised."""

    received: int
    rejected: int
    handled: int
    failed: int


class CommandDispatcher:
    """Validates command queries and passes the valid ones to ``handler``.

    handler: the daemon's handler (synchronous or asynchronous), or None (every command is
    refused). The counters are written under ``_lock`` and read without it.
    """

    def __init__(
        self, keys: RobotKeys, handler: CommandHandler | AsyncCommandHandler | None
    ) -> None:
        self._prefix = keys.cmd_prefix + "/"
        self._handler = handler
        self._lock = threading.Lock()
        self._received = self._rejected = self._handled = self._failed = 0

    def verb_of(self, key: str) -> str:
        """The verb named by a query key; raise CommandError for wildcard or foreign keys."""
        if not key.startswith(self._prefix):
            raise CommandError(f"key {key[:80]!r} is not under {self._prefix}")
        verb = key[len(self._prefix) :]
        if not verb or "/" in verb or any(w in verb for w in _WILDCARDS):
            raise CommandError(f"command key must name exactly one verb, got {verb[:40]!r}")
        return verb

    def _parse(self, key: str, payload: bytes) -> tuple[str, Command | bytes]:
        """(verb, command), or (verb, the refusal's reply payload); counts."""
        verb = "?"
        with self._lock:
            self._received += 1
            try:
                verb = self.verb_of(key)
                command = parse_command(verb, payload)
            except CommandError as exc:
                self._rejected += 1
                logger.info("rejected command on %s: %s", key[:80], exc)
                return verb, encode_reply(CommandReply.refused(str(exc)), verb=verb)
            if self._handler is None:
                self._rejected += 1
                return verb, encode_reply(CommandReply.refused("no command handler"), verb=verb)
            self._handled += 1
        return verb, command

    def submit(self, key: str, payload: bytes, reply: Callable[[bytes], None]) -> None:
        """Validate and hand over; ``reply`` is called exactly once with the reply payload, at
        once for a refusal or a synchronous handler, later (any thread) for an async one."""
        handler = self._handler
        if not hasattr(handler, "accept"):
            reply(self.dispatch(key, payload))
            return
        verb, parsed = self._parse(key, payload)
        if isinstance(parsed, bytes):
            reply(parsed)
            return

        def respond(result: CommandReply) -> None:
            reply(encode_reply(result, verb=verb))

        try:
            handler.accept(parsed, respond)  # type: ignore[union-attr]
        except Exception as exc:  # the handler is the daemon's code; a bug must not kill zenoh
            self._count_failure()
            logger.exception("command handler failed on %r", parsed)
            respond(CommandReply.refused(f"internal error: {type(exc).__name__}: {exc}"))

    def dispatch(self, key: str, payload: bytes) -> bytes:
        """Reply payload for one query, with a synchronous handler; never raises."""
        verb, parsed = self._parse(key, payload)
        if isinstance(parsed, bytes):
            return parsed
        handler = self._handler
        if not hasattr(handler, "handle"):
            return encode_reply(CommandReply.refused("internal error: no handle()"), verb=verb)
        with self._lock:
            try:
                result: object = handler.handle(parsed)  # type: ignore[union-attr]
            except Exception as exc:  # the handler is the daemon's code; a bug must not kill zenoh
                self._failed += 1
                logger.exception("command handler failed on %r", parsed)
                result = CommandReply.refused(f"internal error: {type(exc).__name__}: {exc}")
            if not isinstance(result, CommandReply):
                self._failed += 1
                result = CommandReply.refused("internal error: handler returned no CommandReply")
        return encode_reply(result, verb=verb)

    def _count_failure(self) -> None:
        with self._lock:
            self._failed += 1

    def counters(self) -> DispatchCounters:
        # Lock-free on purpose: a status query must not wait behind a slow handler.
        return DispatchCounters(self._received, self._rejected, self._handled, self._failed)
