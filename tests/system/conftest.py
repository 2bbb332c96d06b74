"""System-test fixtures: real ``qbotd`` processes on free loopback ports, real zenoh sessions.

The helpers are in ``tests/system/processes.py`` (processes, ports, configs) and
``tests/system/peers.py`` (zenoh sessions, clients, the state log); they are exported from
here as well. ``spawn`` checks that no member of any process group outlives the test.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.system.peers import (
    ROBOT,
    STATE_KEY,
    Received,
    StateLog,
    client,
    client_when_up,
    finite3,
    session_config,
    wait_status,
)
from tests.system.processes import (
    DEPLOY_ZENOH,
    REPO,
    SIM_BASE_TOML,
    QbotdProcess,
    Spawn,
    endpoint_of,
    free_port,
    plant_config,
    python_m,
    sim_args,
)

__all__ = [
    "DEPLOY_ZENOH",
    "REPO",
    "ROBOT",
    "SIM_BASE_TOML",
    "STATE_KEY",
    "QbotdProcess",
    "Received",
    "Spawn",
    "StateLog",
    "client",
    "client_when_up",
    "endpoint_of",
    "finite3",
    "free_port",
    "plant_config",
    "python_m",
    "session_config",
    "sim_args",
    "spawn",
    "wait_status",
]


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Spawn]:
    """Start qbotd processes (cwd: tmp_path); all are killed, with their children, at the end."""
    started: list[QbotdProcess] = []

    def start(*args: str, name: str = "qbotd", cwd: Path | None = None) -> QbotdProcess:
        where = cwd or tmp_path
        where.mkdir(parents=True, exist_ok=True)
        proc = QbotdProcess(args, cwd=where, name=f"{name}-{len(started)}")
        started.append(proc)
        return proc

    yield start
    for proc in started:
        proc.close()
    left = {p.pgid: p.members() for p in started if p.members()}
    assert not left, f"processes left behind: {left}"
