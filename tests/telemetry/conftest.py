"""Fixtures: the real daemon on the plant with zenoh on a free loopback port, and a client.

``daemon`` is one per module (tests sharing it leave it idle or stopped; counters are
compared before and after); ``fresh_daemon`` makes one per call for tests that need exact
counts or their own limits.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest

from qbotd.telemetry import QbotClient
from tests.telemetry.live import LiveDaemon, free_port, live_config


@pytest.fixture
def port() -> int:
    return free_port()


@pytest.fixture(scope="module")
def daemon() -> Iterator[LiveDaemon]:
    """One daemon for the module. Command admission is not these tests' subject
    (test_command_rate's): the bucket is as wide as the config allows."""
    with LiveDaemon(live_config(telemetry__command_rate_hz=1000.0,
                                telemetry__command_burst=1000)) as live:  # fmt: skip
        yield live


@pytest.fixture
def client(daemon: LiveDaemon) -> Iterator[QbotClient]:
    with daemon.client() as c:
        yield c


@pytest.fixture
def fresh_daemon() -> Iterator[Callable[..., LiveDaemon]]:
    """A factory of started daemons (``live_config`` keywords), all closed at the end."""
    made: list[LiveDaemon] = []

    def make(**config: Any) -> LiveDaemon:
        live = LiveDaemon(live_config(**config))
        made.append(live)
        return live.start()

    yield make
    errors: list[BaseException] = []
    for live in made:  # every one is closed, even after another failed to
        try:
            live.close()
        except BaseException as exc:  # noqa: BLE001 - the first is raised below
            errors.append(exc)
    if errors:
        raise errors[0]
