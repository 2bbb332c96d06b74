"""A flood of commands against a real daemon (``qbotd run`` on the plant) over real zenoh:
the loop keeps its rate, the excess is refused "rate limited" and counted, a stop sent in the
middle of the flood takes effect."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from qbotd.telemetry.commands import decode_reply
from qbotd.telemetry.flood import FLOOD_MIX, CommandFlood, command_flood
from tests.system.conftest import (
    ROBOT,
    Spawn,
    client,
    endpoint_of,
    free_port,
    plant_config,
    spawn,
    wait_status,
)

__all__ = ["spawn"]  # the fixture, imported for this module

pytestmark = pytest.mark.system

FLOOD_HZ = 1000.0


def running_daemon(spawn: Spawn, directory: Path, limit: tuple[float, int] | None) -> int:
    port = free_port()
    config = plant_config(directory, port, max_duration_s=120.0, command_limit=limit)
    spawn("run", "--config", str(config), name="robot")
    with client(port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        assert c.command(ROBOT, "start").ok
        wait_status(c, lambda s: s["mode"] == "running", 10.0)
    return port


@pytest.mark.alone
@pytest.mark.timing
def test_a_flood_keeps_the_loop_rate_and_a_stop_in_it_takes_effect(
    spawn: Spawn, tmp_path: Path
) -> None:
    """The daemon's defaults (command_rate_hz 20, command_burst 10, stop_holdoff_s 2).
    Measured on the shared 2-core machine, 14 floods of 1000 a second (this test and the
    benchmark): 99.0 to 100.2 ticks/s and 0 to 9 single overruns (0 on a quiet machine; the
    unlimited daemon had as many without a flood in those minutes: the machine's, not the
    commands'); the same flood on the unlimited daemon: 91.3 to 100.1 ticks/s, up to 9."""
    port = running_daemon(spawn, tmp_path / "robot", None)
    endpoint = endpoint_of(port)
    result: list[CommandFlood] = []
    flood = threading.Thread(
        target=lambda: result.append(command_flood(endpoint, ROBOT, FLOOD_HZ, 2.5)), daemon=True
    )
    with client(port, timeout_s=5.0) as operator:
        flood.start()
        time.sleep(1.0)  # well inside the flood; its last 1.5 s are within the stop's holdoff
        began = time.monotonic()
        reply = operator.command(ROBOT, "stop")
        stop_s = time.monotonic() - began
        flood.join(30.0)
        status = operator.status(ROBOT)
        # and a flood of stops among the garbage: coalesced, the loop keeps its rate
        stops = command_flood(endpoint, ROBOT, FLOOD_HZ, 2.0, mix=(*FLOOD_MIX, ("stop", b"")))
    assert reply.ok and reply.mode == "stopped", reply
    assert status["mode"] == "stopped" and status["runs"] == 1, status
    (during,) = result
    print(f"stop answered in {stop_s * 1e3:.0f} ms; {during}; {stops}")
    assert during.answered == during.sent and during.rate_limited >= 0.9 * during.sent
    assert during.accepted == 0  # every start of the flood was refused or rate limited
    assert status["telemetry"]["commands_rate_limited"] >= during.rate_limited
    for phase in (during, stops):
        assert phase.tick_rate_hz > 97.0, phase  # 100 Hz; a loop losing ticks shows here
        assert phase.overruns is not None and phase.overruns <= 20, phase  # no streak: a
        # streak of 10 (daemon.overrun_streak) would have faulted the daemon
        assert phase.mode_after != "fault", phase
    assert stop_s < 1.0, stop_s


def test_the_excess_of_a_burst_is_refused_and_counted_by_a_real_daemon(
    spawn: Spawn, tmp_path: Path
) -> None:
    """[telemetry] command_rate_hz / command_burst of ``qbotd run``: with no refill to speak
    of, exactly the burst is admitted; stops pass regardless."""
    port = free_port()
    config = plant_config(tmp_path / "robot", port, command_limit=(0.001, 4))
    spawn("run", "--config", str(config), name="robot")
    with client(port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        replies = [decode_reply(c.command_raw(ROBOT, "start", b"\xc1")) for _ in range(12)]
        assert [r.error == "rate limited" for r in replies] == [False] * 4 + [True] * 8
        assert all(c.command(ROBOT, "stop").ok for _ in range(5))
        telemetry = c.status(ROBOT)["telemetry"]
    assert telemetry["commands_rate_limited"] == 8
    assert telemetry["commands_received"] == 12 + 5
