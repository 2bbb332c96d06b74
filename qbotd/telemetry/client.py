"""Client side of the protocol (used by qbotctl and tests): find robots, query, command, watch."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from typing import Any, Final

import msgpack
import zenoh

from qbotd.telemetry.commands import CommandReply, decode_reply
from qbotd.telemetry.config import ZenohSettings, make_zenoh_config
from qbotd.telemetry.diagnose import (
    connected,
    endpoints_of,
    explain_no_answer,
    not_connected,
    open_session,
)
from qbotd.telemetry.errors import NoReplyError, TelemetryConfigError, TelemetryError
from qbotd.telemetry.keys import ALL_ALIVE, RobotKeys, robot_id_from_key
from qbotd.telemetry.schema import decode_map

__all__ = ["QbotClient", "to_json"]

DEFAULT_TIMEOUT_S: Final = 2.0
_POLL_S: Final = 0.02


def _matching(querier: zenoh.Querier) -> bool:
    # The 1.10 stubs say bool; the binding returns a MatchingStatus with ``.matching``.
    status: Any = querier.matching_status
    return bool(getattr(status, "matching", status))


class QbotClient:
    """A zenoh session for talking to qbotd daemons.

    settings: endpoints and credentials (embedded default: connect to tcp/127.0.0.1:7447,
    listen nowhere). timeout_s: how long to wait for a daemon to answer.
    """

    def __init__(
        self, *, settings: ZenohSettings | None = None, timeout_s: float = DEFAULT_TIMEOUT_S
    ) -> None:
        if not timeout_s > 0:
            raise TelemetryConfigError("timeout_s must be positive")
        self.timeout_s = timeout_s
        config = make_zenoh_config(settings or ZenohSettings(), client=True)
        self._connect = endpoints_of(config, "connect")
        self._session = open_session(config)

    def close(self) -> None:
        self._session.close()  # type: ignore[no-untyped-call]

    def __enter__(self) -> QbotClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def alive(self) -> list[str]:
        """Robot ids whose liveliness token is visible (waits up to the timeout for the first)."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            found: set[str] = set()
            for reply in self._session.liveliness().get(ALL_ALIVE, timeout=self.timeout_s):
                if reply.ok is not None:
                    robot = robot_id_from_key(str(reply.ok.key_expr))
                    if robot is not None:
                        found.add(robot)
            if found or time.monotonic() >= deadline:
                return sorted(found)
            time.sleep(_POLL_S * 5)

    def connected(self) -> bool:
        """Whether this session reached any zenoh peer or router."""
        return connected(self._session)

    def not_connected(self) -> TelemetryError:
        """The error saying why this session reached nobody."""
        return not_connected(self._connect)

    def _query(self, key: str, payload: bytes | None) -> bytes:
        querier = self._session.declare_querier(key, timeout=self.timeout_s)
        try:
            deadline = time.monotonic() + self.timeout_s
            # Send only once a queryable is known: a command is never retried blindly.
            while not _matching(querier):
                if time.monotonic() >= deadline:
                    robot = robot_id_from_key(key) or "?"
                    raise explain_no_answer(
                        self._session, key, robot, self._connect, self.timeout_s
                    )
                time.sleep(_POLL_S)
            for reply in querier.get(payload=payload):
                if reply.ok is not None:
                    return reply.ok.payload.to_bytes()
                if reply.err is not None:
                    raise TelemetryError(f"{key}: {reply.err.payload.to_bytes()[:200]!r}")
            raise NoReplyError(f"no reply on {key} within {self.timeout_s:g} s")
        finally:
            querier.undeclare()  # type: ignore[no-untyped-call]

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

    def subscribe(self, key: str, on_payload: Callable[[bytes], None]) -> zenoh.Subscriber[None]:
        """Call ``on_payload`` with each sample's bytes (from a zenoh thread)."""
        return self._session.declare_subscriber(
            key, lambda sample: on_payload(sample.payload.to_bytes())
        )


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
