"""The telemetry benchmark functions against a real daemon (``qbotd run`` on the plant): they
measure, they do not judge (speed is the benchmark's to print, not a test's to assert)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from qbotd.telemetry.bench import command_flood, state_latency
from tests.system.conftest import (
    ROBOT,
    Spawn,
    client,
    endpoint_of,
    free_port,
    plant_config,
    wait_status,
)
from tests.system.conftest import spawn as spawn  # the fixture

pytestmark = pytest.mark.system


@pytest.mark.timing  # sample counts over a wall-clock window
def test_state_latency_and_command_flood_report_both_sides(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    spawn("run", "--config", str(plant_config(tmp_path, port, command_limit=None)), name="robot")
    with client(port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
    latency = state_latency(endpoint_of(port), ROBOT, 1.5)
    # 100 Hz each for 1.5 s; generous for a loaded machine (measured 148 to 150 of 150)
    assert latency.daemon_samples > 75 and latency.plain_samples > 75, latency
    assert 0.0 < latency.daemon_p50_s <= latency.daemon_p99_s < 1.0, latency
    assert 0.0 < latency.plain_p50_s <= latency.plain_p99_s < 1.0, latency
    assert math.isclose(latency.ratio_p50, latency.daemon_p50_s / latency.plain_p50_s)
    flood = command_flood(endpoint_of(port), ROBOT, 200.0, 1.0)
    assert flood.sent == 200 and flood.answered == flood.sent == flood.refused + flood.accepted
    assert flood.rate_limited >= 200 - 10 - 1 * 20 - 5, flood  # burst 10, 20 a second
    assert flood.accepted <= 1 and flood.mode_after != "fault", flood  # its one valid start
    assert flood.tick_rate_hz > 50.0, flood
