"""Turn one command query (key, payload bytes) into one reply payload; no zenoh in here."""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

from qbotd.telemetry.commands import CommandHandler, CommandReply, encode_reply, parse_command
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
    """Validates command queries and calls ``handler`` with at most one command at a time.

    handler: the daemon's CommandHandler, or None (every command is refused).
    """

    def __init__(self, keys: RobotKeys, handler: CommandHandler | None) -> None:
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

    def dispatch(self, key: str, payload: bytes) -> bytes:
        """Reply payload for one query; never raises."""
        with self._lock:
            self._received += 1
            verb = "?"
            try:
                verb = self.verb_of(key)
                command = parse_command(verb, payload)
            except CommandError as exc:
                self._rejected += 1
                logger.info("rejected command on %s: %s", key[:80], exc)
                return encode_reply(CommandReply.refused(str(exc)), verb=verb)
            if self._handler is None:
                self._rejected += 1
                return encode_reply(CommandReply.refused("no command handler"), verb=verb)
            self._handled += 1
            try:
                result: object = self._handler.handle(command)
            except Exception as exc:  # the handler is the daemon's code; a bug must not kill zenoh
                self._failed += 1
                logger.exception("command handler failed on %r", command)
                result = CommandReply.refused(f"internal error: {type(exc).__name__}: {exc}")
            if not isinstance(result, CommandReply):
                self._failed += 1
                result = CommandReply.refused("internal error: handler returned no CommandReply")
            return encode_reply(result, verb=verb)

    def counters(self) -> DispatchCounters:
        # Lock-free on purpose: a status query must not wait behind a slow handler.
        return DispatchCounters(self._received, self._rejected, self._handled, self._failed)
