"""The daemon's tick on the in-process plant: lifecycle, late start, gate, safety, commands."""

from __future__ import annotations

import math

import pytest

from drivers.hal import BaseEventKind, Pose2D
from drivers.plant import PlantParams
from gains import GainTable
from qbotd.control.modes import Mode
from qbotd.runtime.daemon import Request
from tests.daemon.conftest import Rig


def test_a_run_goes_idle_starting_running_finished(table: GainTable) -> None:
    rig = Rig(table)
    assert rig.mode() is Mode.IDLE
    assert rig.start() is None
    assert rig.mode() is Mode.STARTING
    rig.run_until_end()
    assert rig.mode() is Mode.FINISHED
    assert rig.capture.kinds()[:3] == ["starting", "running", "finished"]
    summary = rig.daemon.summary
    assert summary is not None and summary.settle_time_s is not None
    assert summary.settle_time_s < 6.0
    assert abs(summary.duration_s - 27.0) < 0.02
    # after the run the base is stopped and stays stopped
    rig.step(20)
    assert rig.capture.ticks[-1].u == (0.0, 0.0)
    assert rig.plant.state().left_mps == 0.0


def test_late_start_trajectory_time_waits_for_motion(table: GainTable) -> None:
    rig = Rig(table, plant=PlantParams(start_delay_s=2.0))
    rig.start()
    rig.step(150)  # 1.5 s: the base has not moved yet
    assert rig.mode() is Mode.STARTING and rig.daemon.t_s == 0.0
    rig.step(60)
    assert rig.mode() is Mode.RUNNING
    running = next(e for e in rig.capture.events if e.kind == "running")
    assert 2.0 <= running.stamp_s <= 2.1
    assert rig.daemon.t_s < 0.15  # the clock started when the wheels turned, not at the command
    rig.run_until_end()
    summary = rig.daemon.summary
    assert summary is not None and summary.settle_time_s is not None and summary.settle_time_s < 6.0


def test_late_start_with_the_clock_at_the_command_is_worse(table: GainTable) -> None:
    results = {}
    for start_on in ("motion", "command"):
        rig = Rig(table, plant=PlantParams(start_delay_s=2.0), run__start_on=start_on)
        rig.start()
        rig.run_until_end()
        assert rig.daemon.summary is not None
        results[start_on] = rig.daemon.summary.max_position_error_m
    assert results["motion"] < 0.11 < results["command"]


def test_motion_timeout_faults(table: GainTable) -> None:
    rig = Rig(table, plant=PlantParams(start_delay_s=100.0), run__motion_timeout_s=1.0)
    rig.start()
    rig.step(120)
    assert rig.mode() is Mode.FAULT
    assert "did not move" in rig.daemon.reason


def test_heading_starts_on_the_branch_nearest_the_reference(table: GainTable) -> None:
    summaries = []
    for theta in (math.pi / 2, math.pi / 2 + 4 * math.pi, math.pi / 2 - 2 * math.pi):
        rig = Rig(table, x0=Pose2D(0.4, 0.0, theta))
        assert rig.start() is None
        rig.run_until_end()
        assert rig.daemon.summary is not None
        summaries.append(rig.daemon.summary)
        assert abs(rig.capture.ticks[5].error[2]) < 0.1
    assert summaries[0].settle_time_s == summaries[1].settle_time_s == summaries[2].settle_time_s


@pytest.mark.parametrize(
    ("x0", "reason"),
    [
        (Pose2D(0.9, 0.0, math.pi / 2), "outside the safe start region"),
        (Pose2D(0.0, 0.6, math.pi / 2), "outside the safe start region"),
        (Pose2D(0.5, 0.0, -math.pi / 2), "beyond"),
    ],
    ids=["far-x", "far-y", "backwards"],
)
def test_start_outside_the_gate_is_refused_with_the_reason(table: GainTable, x0: Pose2D, reason: str) -> None:
    rig = Rig(table, x0=x0)
    refusal = rig.start()
    assert refusal is not None and reason in refusal
    assert rig.mode() is Mode.IDLE
    assert "start_refused" in rig.capture.kinds()
    rig.step(10)
    assert rig.plant.state().pose == x0  # nothing moved


def test_gate_can_be_disabled_per_start(table: GainTable) -> None:
    rig = Rig(table, x0=Pose2D(0.9, 0.0, math.pi / 2))
    assert rig.start(check_gate=False) is None


def test_bumper_stops_at_once(table: GainTable) -> None:
    rig = Rig(table)
    rig.start()
    rig.step(200)
    rig.base.inject(BaseEventKind.BUMPER_PRESSED, "centre")
    rig.step(1)
    assert rig.mode() is Mode.FAULT and "bumper" in rig.daemon.reason
    assert rig.capture.ticks[-1].u == (0.0, 0.0)
    assert rig.plant.state().left_mps == rig.plant.state().right_mps == 0.0
    assert {"base_bumper_pressed", "fault"} <= set(rig.capture.kinds())


@pytest.mark.parametrize(("blind_s", "survives"), [(0.3, True), (1.0, False)])
def test_mocap_loss_coasts_then_stops(table: GainTable, blind_s: float, survives: bool) -> None:
    rig = Rig(table)
    rig.start()
    rig.step(300)
    rig.pose.blind_until_s = rig.now_s + blind_s
    rig.step(int(blind_s / rig.dt_s) + 20)
    if survives:
        assert rig.mode() is Mode.RUNNING
        coasting = [t for t in rig.capture.ticks[-60:] if t.pose_age_s > 0.05]
        assert coasting and all(math.isfinite(t.pose[0]) for t in coasting)
        rig.run_until_end()
        assert rig.mode() is Mode.FINISHED
    else:
        assert rig.mode() is Mode.FAULT and "mocap lost" in rig.daemon.reason


def test_geofence_stops(table: GainTable) -> None:
    rig = Rig(table, safety__geofence_m=(-0.45, 2.0, -2.0, 2.0))
    rig.start()
    rig.run_until_end()
    assert rig.mode() is Mode.FAULT and "geofence" in rig.daemon.reason


def test_stop_and_load_requests(table: GainTable) -> None:
    rig = Rig(table)
    rig.start()
    rig.step(50)
    assert "stop first" in (rig.daemon.apply_now(Request("load", table=table), rig.now_s) or "")
    assert "already" in (rig.start() or "")
    assert rig.daemon.apply_now(Request("stop"), rig.now_s) is None
    assert rig.mode() is Mode.STOPPED
    assert rig.daemon.apply_now(Request("load", table=table, table_name="again"), rig.now_s) is None
    assert rig.daemon.table_name == "again"
    assert rig.start() is None  # a new run after a stop


def test_overrun_streak_faults(table: GainTable) -> None:
    rig = Rig(table)
    rig.start()
    rig.step(10)
    rig.daemon.overrun_streak(10)
    rig.step(1)
    assert rig.mode() is Mode.FAULT and "overran" in rig.daemon.reason


def test_idle_commands_zero_and_publishes_every_tick(table: GainTable) -> None:
    rig = Rig(table)
    rig.step(25)
    assert len(rig.capture.ticks) == 25
    assert [t.seq for t in rig.capture.ticks] == list(range(25))
    assert all(t.u == (0.0, 0.0) and t.mode == "idle" for t in rig.capture.ticks)


def test_start_with_an_expected_pose_checks_it(table: GainTable) -> None:
    rig = Rig(table)
    refusal = rig.start(expected_x0=(0.5, 0.1, math.pi / 2))
    assert refusal is not None and "from the expected x0" in refusal
    assert rig.mode() is Mode.IDLE
    assert rig.start(expected_x0=(0.41, 0.0, math.pi / 2 + 0.1)) is None


def test_the_last_tick_of_a_run_carries_its_end_mode(table: GainTable) -> None:
    rig = Rig(table, run__max_duration_s=1.0)
    rig.start()
    rig.run_until_end()
    last = rig.capture.ticks[-1]
    assert last.mode == "finished" and last.u == (0.0, 0.0) and last.t_s == 1.0
