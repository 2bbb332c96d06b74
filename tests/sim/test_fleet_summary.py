"""The fleet's summary (qbotd.sim.fleet_summary): each robot judged in its own frame, the
closest approach between any two true tracks, the start spread, the faults."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from gains import load_table
from qbotd.control.table_source import resolve_table
from qbotd.runtime.records import Event
from qbotd.sim.fleet_formation import plan_fleet
from qbotd.sim.fleet_summary import fleet_figures, min_separation_m, robot_truth, turn_track

TABLE = "builtin:circle_r0.5_T9"


def _nominal_track(start_s: float, seconds: float, turn_rad: float) -> np.ndarray:
    """The table's nominal from ``start_s``, turned into the lab by ``turn_rad``, at 100 Hz."""
    table = load_table(resolve_table(TABLE))
    t = np.arange(0.0, seconds, 0.01)
    prof = table.reference.profile(t)
    track = np.stack([start_s + t, prof.x_m, prof.y_m, prof.theta_rad], axis=1)
    return turn_track(track, turn_rad)


def _run(start_s: float, end_s: float, kind: str = "finished") -> list[Event]:
    return [Event("running", start_s, "started"), Event(kind, end_s, "done")]


def test_a_robot_on_its_turned_circle_is_judged_in_its_own_frame() -> None:
    table = load_table(resolve_table(TABLE))
    plan = plan_fleet(4, "follow", table=TABLE, start_pose=(0.4, 0.0, math.pi / 2))[2]
    track = _nominal_track(100.0, 4.0, -plan.frame_rotation_rad)  # on the nominal, turned
    truth = robot_truth(plan, table, track, _run(100.0, 103.9), 0.0)
    assert truth["truth_max_position_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert truth["truth_settle_time_s"] == pytest.approx(0.0)
    # judged in the lab frame instead, the same track is a whole circle's width off
    unturned = robot_truth(plan_fleet(1, "follow", table=TABLE, start_pose=(0.4, 0.0, 0.0))[0],
                           table, track, _run(100.0, 103.9), 0.0)  # fmt: skip
    assert unturned["truth_max_position_error_m"] > 0.9


def test_min_separation_is_the_closest_approach_within_the_window() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    a = np.stack([t, t * 0.1, np.zeros_like(t), np.zeros_like(t)], axis=1)  # x from 0 to 1
    b = np.stack([t + 0.005, 1.0 - t * 0.1, np.full_like(t, 0.3), np.zeros_like(t)], axis=1)
    assert min_separation_m([a, b], 0.0, 10.0) == pytest.approx(0.3, abs=1e-3)  # at t = 5
    assert min_separation_m([a, b], 0.0, 2.0) == pytest.approx(math.hypot(0.6, 0.3), abs=1e-3)
    assert min_separation_m([a], 0.0, 10.0) is None


def test_fleet_figures_take_the_worst_robot_and_the_spread_of_the_starts() -> None:
    tracks = [_nominal_track(100.0, 5.0, phi) for phi in (0.0, math.pi)]
    robots = [
        {"robot_id": "qbot1", "mode": "finished", "truth_settle_time_s": 1.5, "overruns": 0},
        {"robot_id": "qbot2", "mode": "finished", "truth_settle_time_s": 2.5, "overruns": 3},
    ]
    figures = fleet_figures(robots, [_run(100.0, 104.0), _run(100.004, 104.0)], tracks)
    assert figures.robots == figures.finished == 2
    assert figures.worst_settle_time_s == 2.5
    assert figures.start_spread_s == pytest.approx(0.004)
    assert figures.min_separation_m == pytest.approx(1.0, abs=1e-6)  # opposite on r = 0.5
    assert figures.faults == [] and figures.overruns == 3


def test_a_timed_start_counts_from_its_instant_not_its_first_tick() -> None:
    tracks = [_nominal_track(100.0, 5.0, phi) for phi in (0.0, math.pi)]
    robots = [{"robot_id": f"qbot{k}", "mode": "finished", "truth_settle_time_s": 1.0}
              for k in (1, 2)]  # fmt: skip
    late = [Event("running", 100.007, "started", 0.007), Event("finished", 104.0, "done")]
    figures = fleet_figures(robots, [_run(100.0, 104.0), late], tracks)
    assert figures.start_spread_s == pytest.approx(0.0, abs=1e-9)


def test_a_fault_or_an_unsettled_robot_shows_in_the_fleet() -> None:
    tracks = [_nominal_track(100.0, 5.0, phi) for phi in (0.0, math.pi)]
    robots: list[dict[str, Any]] = [
        {"robot_id": "qbot1", "mode": "finished", "truth_settle_time_s": 1.5},
        {"robot_id": "qbot2", "mode": "fault", "reason": "base offline",
         "truth_settle_time_s": None},
    ]  # fmt: skip
    figures = fleet_figures(robots, [_run(100.0, 104.0), _run(100.0, 101.0, "fault")], tracks)
    assert figures.finished == 1 and figures.worst_settle_time_s is None
    assert figures.faults == [{"robot_id": "qbot2", "reason": "base offline"}]
    missing = fleet_figures(robots, [_run(100.0, 104.0), []], tracks)
    assert missing.start_spread_s is None
