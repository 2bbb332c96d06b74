"""System-test helpers on the zenoh side: peer sessions, qbotctl's client, the state log.

Every session is a peer on 127.0.0.1 with multicast scouting and gossip off; every wait is
bounded in time.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh

from qbotd.telemetry import NoReplyError, QbotClient, TelemetryConfigError, ZenohSettings
from qbotd.telemetry.errors import NotConnectedError
from tests.system.processes import endpoint_of

__all__ = [
    "ROBOT",
    "STATE_KEY",
    "Received",
    "StateLog",
    "client",
    "client_when_up",
    "finite3",
    "session_config",
    "wait_status",
]

ROBOT = "qbot"
STATE_KEY = f"qbot/{ROBOT}/state"


def session_config(port: int, *, config_path: Path | None = None) -> zenoh.Config:
    """A peer session that connects to 127.0.0.1:port (retrying every 50 ms), listens nowhere."""
    if config_path is not None:
        config = zenoh.Config.from_file(str(config_path))
    else:
        config = zenoh.Config.from_json5(json.dumps({
            "mode": "peer",
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        }))  # fmt: skip
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", json.dumps([endpoint_of(port)]))
    retry = {"period_init_ms": 50, "period_max_ms": 100, "period_increase_factor": 1.0}
    config.insert_json5("connect/retry", json.dumps(retry))
    return config


def client(port: int, *, config_path: Path | None = None, timeout_s: float = 3.0) -> QbotClient:
    """A QbotClient (qbotctl's library) on the daemon's endpoint."""
    settings = ZenohSettings(connect=(endpoint_of(port),), config_path=config_path)
    return QbotClient(settings=settings, timeout_s=timeout_s)


def client_when_up(
    port: int, *, config_path: Path | None = None, timeout_s: float = 3.0, wait_s: float = 30.0
) -> QbotClient:
    """A client-mode QbotClient (which fails to open while nobody listens), retried until up."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return client(port, config_path=config_path, timeout_s=timeout_s)
        except (TelemetryConfigError, NotConnectedError):
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.2)


def wait_status(
    c: QbotClient, predicate: Callable[[dict[str, Any]], bool], timeout_s: float
) -> dict[str, Any]:
    """Poll the status until ``predicate`` holds (bounded); the last status."""
    deadline = time.monotonic() + timeout_s
    status: dict[str, Any] = {}
    while time.monotonic() < deadline:
        try:
            status = c.status(ROBOT)
        except NoReplyError:
            status = {}
        if status and predicate(status):
            return status
        time.sleep(0.1)
    pytest.fail(f"status never matched within {timeout_s} s; last: {status}")


@dataclass(frozen=True)
class Received:
    """One state sample as the subscriber got it: local receive time and the decoded map."""

    received_s: float
    state: dict[str, Any]


class StateLog:
    """Its own zenoh session subscribed to the robot's state; optionally a slow callback."""

    def __init__(self, port: int, *, sleep_s: float = 0.0) -> None:
        self._lock = threading.Lock()
        self._samples: list[Received] = []
        self._sleep_s = sleep_s
        self.bad = 0
        self.session = zenoh.open(session_config(port))
        self._sub = self.session.declare_subscriber(STATE_KEY, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        now = time.monotonic()
        try:
            state = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
        except (ValueError, msgpack.UnpackException):
            self.bad += 1
            return
        with self._lock:
            self._samples.append(Received(now, state))
        if self._sleep_s:
            time.sleep(self._sleep_s)

    def samples(self) -> list[Received]:
        with self._lock:
            return list(self._samples)

    def wait_for(self, predicate: Callable[[dict[str, Any]], bool], timeout_s: float) -> Received:
        """The first sample (from now on, bounded wait) whose state satisfies ``predicate``."""
        deadline = time.monotonic() + timeout_s
        seen = 0
        while time.monotonic() < deadline:
            samples = self.samples()
            for r in samples[seen:]:
                if predicate(r.state):
                    return r
            seen = len(samples)
            time.sleep(0.02)
        last = self.samples()[-1:] or None
        pytest.fail(f"no matching state sample within {timeout_s} s; last: {last}")

    def close(self) -> None:
        self._sub.undeclare()  # type: ignore[no-untyped-call]
        self.session.close()  # type: ignore[no-untyped-call]

    def __enter__(self) -> StateLog:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def finite3(value: object) -> bool:
    return (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(v, float) and math.isfinite(v) for v in value)
    )
