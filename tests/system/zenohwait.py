"""Waiting for a daemon's zenoh endpoint (a helper module of the command and zenoh tests)."""

from __future__ import annotations

import time
from pathlib import Path

from qbotd.telemetry import QbotClient
from qbotd.telemetry.errors import NotConnectedError
from tests.system.conftest import client


def client_when_up(
    port: int, *, config_path: Path | None = None, timeout_s: float = 3.0, wait_s: float = 30.0
) -> QbotClient:
    """A QbotClient; a client-mode one fails to open while nobody listens: retried (bounded)."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return client(port, config_path=config_path, timeout_s=timeout_s)
        except NotConnectedError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.2)
