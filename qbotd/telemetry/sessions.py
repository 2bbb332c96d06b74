"""The client's zenoh sessions: one, or one per endpoint when zenoh would use only the first.

A zenoh 1.x session in client mode keeps a single connection: given several connect
endpoints it connects to the first that answers and ignores the rest (a peer-mode session
connects to all of them). So a client-mode config with several endpoints is opened as one
session per endpoint, each with the config's credentials; an endpoint that cannot be
opened is reported and the others are used.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace

import zenoh

from qbotd.telemetry.config import ZenohSettings, make_zenoh_config
from qbotd.telemetry.diagnose import open_session
from qbotd.telemetry.errors import TelemetryError

__all__ = ["Subscription", "is_client_mode", "open_sessions"]


def is_client_mode(config: zenoh.Config) -> bool:
    """Whether the config's mode is "client" (one connection per session)."""
    try:
        return bool(json.loads(config.get_json("mode")) == "client")
    except (zenoh.ZError, ValueError):
        return False


def open_sessions(
    settings: ZenohSettings, config: zenoh.Config, connect: Sequence[str]
) -> tuple[list[zenoh.Session], list[str]]:
    """The sessions for ``config`` (whose connect endpoints are ``connect``), and why any
    endpoint could not be opened; raises the first error when none could."""
    if len(connect) < 2 or not is_client_mode(config):
        return [open_session(config)], []
    sessions: list[zenoh.Session] = []
    errors: list[TelemetryError] = []
    for endpoint in dict.fromkeys(connect):  # in order, each once
        one = make_zenoh_config(replace(settings, connect=(endpoint,)), client=True)
        try:
            sessions.append(open_session(one))
        except TelemetryError as exc:
            errors.append(exc)
    if not sessions:
        raise errors[0]
    return sessions, [str(e) for e in errors]


class Subscription:
    """Subscribers to one key, one per session; ``undeclare`` ends them all."""

    def __init__(self, subscribers: Sequence[zenoh.Subscriber[None]]) -> None:
        self._subscribers = list(subscribers)

    def undeclare(self) -> None:
        """Stop every subscriber."""
        for subscriber in self._subscribers:
            subscriber.undeclare()  # type: ignore[no-untyped-call]
