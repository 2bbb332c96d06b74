"""The command flood fits its window into what the daemon's run has left, so the status
after it still finds the run going (``qbotd bench`` beside CPU hogs lost its flood's
figures to a run that ended first); and with no status after it, the loop's figures come
from the state messages the daemon sent during the flood."""

from __future__ import annotations

from pathlib import Path

import pytest

from qbotd.telemetry.flood import (
    FLOOD_TAIL_S,
    MIN_FLOOD_S,
    FloodError,
    command_flood,
    fitted_seconds,
)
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

RUN_S = 6.0


def running(t_s: float) -> dict[str, object]:
    return {"mode": "running", "t": t_s}


def test_a_window_that_fits_is_kept() -> None:
    assert fitted_seconds(4.0, running(10.0), 26.0) == 4.0
    assert fitted_seconds(4.0, running(25.0), None) == 4.0  # no end given: as asked
    assert fitted_seconds(4.0, {"mode": "idle", "t": 0.0}, 26.0) == 4.0  # no run yet


def test_a_window_past_the_runs_end_is_shortened() -> None:
    assert fitted_seconds(4.0, running(21.0), 26.0) == pytest.approx(5.0 - FLOOD_TAIL_S)


@pytest.mark.parametrize("status", [running(26.0 - FLOOD_TAIL_S - MIN_FLOOD_S / 2),
                                    {"mode": "finished", "t": 26.0},
                                    {"mode": "fault", "t": 3.0}])  # fmt: skip
def test_too_little_left_or_a_run_over_is_an_error(status: dict[str, object]) -> None:
    with pytest.raises(FloodError, match="run"):
        fitted_seconds(4.0, status, 26.0)


@pytest.mark.system
@pytest.mark.timing  # a wall-clock window against a real run
def test_a_flood_asked_for_longer_than_the_run_ends_with_the_run_going(
    spawn: Spawn, tmp_path: Path
) -> None:
    port = free_port()
    config = plant_config(tmp_path, port, max_duration_s=RUN_S, command_limit=None)
    spawn("run", "--config", str(config), name="robot")
    with client(port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        assert c.command(ROBOT, "start").ok
        wait_status(c, lambda s: s["mode"] == "running", 10.0)
    flood = command_flood(endpoint_of(port), ROBOT, 200.0, 30.0, end_t_s=RUN_S)
    assert flood.requested_s == 30.0
    assert MIN_FLOOD_S <= flood.seconds <= RUN_S - FLOOD_TAIL_S, flood
    assert flood.mode_after == "running", flood  # the status after it came before the end
    assert flood.sent == pytest.approx(200.0 * flood.seconds, abs=2)


@pytest.mark.system
@pytest.mark.timing  # a wall-clock window against a real run
def test_without_a_status_after_the_flood_its_tick_rate_comes_from_the_states(
    spawn: Spawn, tmp_path: Path
) -> None:
    port = free_port()  # qbotd sim ends its process with its run: nobody answers after
    # a 3 s run: long enough for the flood's session to join it and ask its first status
    spawn("sim", "--duration", "3", "--no-record", "--zenoh-listen", endpoint_of(port),
          name="sim")  # fmt: skip
    with client(port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "running", 30.0)
    flood = command_flood(endpoint_of(port), ROBOT, 100.0, 5.0)  # no end_t_s: past the end
    assert flood.overruns is None, flood  # no status after the flood
    # the last state seen: the run's last tick, or one before it when the process ended
    # before zenoh sent that one
    assert flood.mode_after in ("running", "finished"), flood
    assert 80.0 < flood.tick_rate_hz < 120.0, flood  # 100 Hz on the daemon's own stamps
