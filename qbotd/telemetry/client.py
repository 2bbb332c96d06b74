"""Client side of the protocol (used by qbotctl and tests): find robots, query, command, watch.

Several endpoints all count. A peer-mode session connects to every endpoint it is given,
but a zenoh 1.x client-mode session (``deploy/zenoh/operator.json5``, every client of a
router) holds one connection, to the first endpoint that answers: that is why
``qbotctl --config operator.json5 --connect A --connect B list`` saw only A's robots. A
client-mode config with several endpoints therefore opens one session per endpoint
(:mod:`qbotd.telemetry.sessions`); robots are listed from all of them, and a query goes out
once, on the first session that sees its queryable.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Final

import msgpack
import zenoh

from qbotd.telemetry.commands import CommandReply, decode_reply
from qbotd.telemetry.config import ZenohSettings, make_zenoh_config
from qbotd.telemetry.diagnose import connected, endpoints_of, explain_no_answer, not_connected
from qbotd.telemetry.errors import NoReplyError, TelemetryConfigError, TelemetryError
from qbotd.telemetry.keys import ALL_ALIVE, RobotKeys, robot_id_from_key
from qbotd.telemetry.schema import decode_map
from qbotd.telemetry.sessions import Subscription, open_sessions

__all__ = ["QbotClient", "Subscription", "to_json"]

DEFAULT_TIMEOUT_S: Final = 2.0
_POLL_S: Final = 0.02
GATHER_S: Final = 0.1  # query_many waits this long at most for the laggards before sending


def _matching(querier: zenoh.Querier) -> bool:
    # The 1.10 stubs say bool; the binding returns a MatchingStatus with ``.matching``.
    status: Any = querier.matching_status
    return bool(getattr(status, "matching", status))


class QbotClient:
    """A zenoh session for talking to qbotd daemons.

    settings: endpoints and credentials (embedded default: connect to tcp/127.0.0.1:7447,
    listen nowhere). timeout_s: how long to wait for a daemon to answer.
    ``unreached`` holds why endpoints of a several-session client could not be opened
    (the others are used; with none reached the constructor raises).
    """

    def __init__(
        self, *, settings: ZenohSettings | None = None, timeout_s: float = DEFAULT_TIMEOUT_S
    ) -> None:
        if not timeout_s > 0:
            raise TelemetryConfigError("timeout_s must be positive")
        self.timeout_s = timeout_s
        settings = settings or ZenohSettings()
        config = make_zenoh_config(settings, client=True)
        self._connect = endpoints_of(config, "connect")
        self._sessions, self.unreached = open_sessions(settings, config, self._connect)
        self._session = self._sessions[0]

    def close(self) -> None:
        for session in self._sessions:
            session.close()  # type: ignore[no-untyped-call]

    def __enter__(self) -> QbotClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def alive(self) -> list[str]:
        """Robot ids whose liveliness token is visible (waits up to the timeout for the first)."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            found: set[str] = set()
            handlers = [s.liveliness().get(ALL_ALIVE, timeout=self.timeout_s)
                        for s in self._sessions]  # fmt: skip
            for handler in handlers:
                for reply in handler:
                    if reply.ok is not None:
                        robot = robot_id_from_key(str(reply.ok.key_expr))
                        if robot is not None:
                            found.add(robot)
            if found or time.monotonic() >= deadline:
                return sorted(found)
            time.sleep(_POLL_S * 5)

    def connected(self) -> bool:
        """Whether this client reached any zenoh peer or router."""
        return any(connected(session) for session in self._sessions)

    def not_connected(self) -> TelemetryError:
        """The error saying why this session reached nobody."""
        return not_connected(self._connect)

    def _query(self, key: str, payload: bytes | None) -> bytes:
        answer = self.query_many([key], payload)[0]
        if isinstance(answer, TelemetryError):
            raise answer
        return answer

    def query_many(
        self, keys: Sequence[str], payload: bytes | None
    ) -> list[bytes | TelemetryError]:
        """Query every key with ``payload``, together: the reply payload or the error, per key.

        Each query is sent only once a queryable for it is known (a command is never
        retried blindly). Those known together are sent back to back without waiting for
        replies, so commands to many robots leave within microseconds of each other; one
        not known within GATHER_S of the first is not waited for: the others go, and it
        goes when its queryable shows up (until the timeout). Then the replies are read.
        """
        declared = [[s.declare_querier(k, timeout=self.timeout_s) for s in self._sessions]
                    for k in keys]  # fmt: skip
        try:
            start = time.monotonic()
            first_s: float | None = None  # when the first queryable was seen
            chosen: dict[int, zenoh.Querier] = {}
            sent: dict[int, Any] = {}
            while True:
                for i, queriers in enumerate(declared):
                    found = None if i in chosen else next(filter(_matching, queriers), None)
                    if found is not None:  # the first session that sees it; only there
                        chosen[i] = found
                now = time.monotonic()
                if chosen and first_s is None:
                    first_s = now
                everyone = len(chosen) == len(keys) or now - start >= self.timeout_s
                if everyone or (first_s is not None and now - first_s >= GATHER_S):
                    for i in chosen.keys() - sent.keys():
                        sent[i] = chosen[i].get(payload=payload)
                if everyone:
                    break
                time.sleep(_POLL_S)
            return [self._answer(k, sent.get(i)) for i, k in enumerate(keys)]
        finally:
            for queriers in declared:
                for querier in queriers:
                    querier.undeclare()  # type: ignore[no-untyped-call]

    def _answer(self, key: str, replies: Any) -> bytes | TelemetryError:
        if replies is None:  # no queryable seen: say why
            robot = robot_id_from_key(key) or "?"
            session = next((s for s in self._sessions if connected(s)), self._session)
            return explain_no_answer(session, key, robot, self._connect, self.timeout_s)
        for reply in replies:
            if reply.ok is not None:
                payload: bytes = reply.ok.payload.to_bytes()
                return payload
            if reply.err is not None:
                return TelemetryError(f"{key}: {reply.err.payload.to_bytes()[:200]!r}")
        return NoReplyError(f"no reply on {key} within {self.timeout_s:g} s")

    def status(self, robot_id: str) -> dict[str, Any]:
        """The decoded status map of ``robot_id``."""
        return decode_map(self._query(RobotKeys(robot_id).status, None))

    def command_raw(self, robot_id: str, verb: str, payload: bytes) -> bytes:
        """Send raw bytes as a command (for tools and fuzzing); the raw reply payload."""
        return self._query(RobotKeys(robot_id).cmd(verb), payload)

    def command(
        self, robot_id: str, verb: str, args: Mapping[str, Any] | None = None
    ) -> CommandReply:
        """Send a command with msgpack-encoded ``args`` (None: empty payload)."""
        payload = msgpack.packb(dict(args), use_bin_type=True) if args else b""
        return decode_reply(self.command_raw(robot_id, verb, payload))

    def subscribe(self, key: str, on_payload: Callable[[bytes], None]) -> Subscription:
        """Call ``on_payload`` with each sample's bytes (from a zenoh thread), on every
        session (a robot two endpoints both reach is heard twice: dedupe by ``seq``)."""
        return Subscription([
            s.declare_subscriber(key, lambda sample: on_payload(sample.payload.to_bytes()))
            for s in self._sessions
        ])  # fmt: skip

    def subscribe_keyed(self, key: str, on_sample: Callable[[str, bytes], None]) -> Subscription:
        """As :meth:`subscribe`, calling ``on_sample(key, payload)`` (for wildcard keys)."""
        return Subscription([
            s.declare_subscriber(
                key, lambda sample: on_sample(str(sample.key_expr), sample.payload.to_bytes())
            )
            for s in self._sessions
        ])  # fmt: skip

    def command_many(
        self, robot_ids: Sequence[str], verb: str, args: Mapping[str, Any] | None = None
    ) -> list[CommandReply | TelemetryError]:
        """Send one command to every robot together (:meth:`query_many`); a reply or error each."""
        payload = msgpack.packb(dict(args), use_bin_type=True) if args else b""
        answers = self.query_many([RobotKeys(r).cmd(verb) for r in robot_ids], payload)
        out: list[CommandReply | TelemetryError] = []
        for answer in answers:
            try:
                out.append(answer if isinstance(answer, TelemetryError) else decode_reply(answer))
            except TelemetryError as exc:
                out.append(exc)
        return out

    def status_many(self, robot_ids: Sequence[str]) -> list[dict[str, Any] | TelemetryError]:
        """Every robot's status map (queried together), or the error."""
        out: list[dict[str, Any] | TelemetryError] = []
        for answer in self.query_many([RobotKeys(r).status for r in robot_ids], None):
            try:
                out.append(answer if isinstance(answer, TelemetryError) else decode_map(answer))
            except TelemetryError as exc:
                out.append(exc)
        return out


def to_json(value: object) -> str:
    """JSON for script output (non-finite floats become null)."""

    def clean(v: object) -> object:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        if isinstance(v, bytes):
            return v.hex()
        return v

    return json.dumps(clean(value))
