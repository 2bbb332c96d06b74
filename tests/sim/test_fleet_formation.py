"""The fleet's formations (qbotd.sim.fleet_formation) and the frame rotation they rely on:
``[natnet] frame_rotation_rad`` turns the pose the daemon sees, and in the turned frame
robot k's run is the single robot's."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from drivers.hal import Pose2D
from drivers.natnet.options import NatNetOptions, options_for_url
from drivers.natnet.sim.truth import motive_pose
from drivers.options import DriverOptionError
from drivers.pose.projection import GroundProjection
from gains import load_table
from qbotd.control.table_source import resolve_table
from qbotd.sim.fleet_config import FleetRunParams, write_robot_config
from qbotd.sim.fleet_formation import (
    CONCENTRIC_TABLES,
    FormationError,
    default_start,
    plan_fleet,
    rotate_pose,
)

TABLE = "builtin:circle_r0.5_T9"
START = (0.4, 0.0, math.pi / 2)


def test_follow_spaces_the_robots_evenly_and_turns_each_frame_back() -> None:
    plans = plan_fleet(4, "follow", table=TABLE, start_pose=START)
    assert [p.robot_id for p in plans] == ["qbot1", "qbot2", "qbot3", "qbot4"]
    assert [p.rigid_body_id for p in plans] == [1, 2, 3, 4]
    for k, p in enumerate(plans):
        phi = 2 * math.pi * k / 4
        assert math.hypot(p.start_pose[0], p.start_pose[1]) == pytest.approx(0.4)
        assert math.atan2(p.start_pose[1], p.start_pose[0]) % (2 * math.pi) == pytest.approx(phi)
        assert p.frame_rotation_rad == pytest.approx(-phi)
        # in its own frame each robot stands where the single robot does
        assert rotate_pose(p.start_pose, p.frame_rotation_rad) == pytest.approx(START)
    # neighbours 0.4 * sqrt(2) apart at the start
    a, b = plans[0].start_pose, plans[1].start_pose
    assert math.hypot(a[0] - b[0], a[1] - b[1]) == pytest.approx(0.4 * math.sqrt(2))


def test_concentric_gives_each_robot_its_own_shipped_circle() -> None:
    plans = plan_fleet(3, "concentric", table=TABLE, start_pose=START)
    assert [p.table for p in plans] == list(CONCENTRIC_TABLES[:3])
    radii = [math.hypot(p.start_pose[0], p.start_pose[1]) for p in plans]
    assert radii == pytest.approx([0.16, 0.4, 0.8])
    with pytest.raises(FormationError, match="at most 4 robots"):
        plan_fleet(5, "concentric", table=TABLE, start_pose=START)


def test_ids_and_counts_are_checked() -> None:
    plans = plan_fleet(2, "follow", table=TABLE, start_pose=START, ids=("red", "blue"))
    assert [p.robot_id for p in plans] == ["red", "blue"]
    with pytest.raises(FormationError, match="--id"):
        plan_fleet(2, "follow", table=TABLE, start_pose=START, ids=("red", "red"))
    with pytest.raises(FormationError, match="--robots"):
        plan_fleet(0, "follow", table=TABLE, start_pose=START)


def test_default_start_is_the_thesis_start_scaled_to_the_circle() -> None:
    assert default_start(load_table(resolve_table(TABLE))) == pytest.approx(START)
    big = load_table(resolve_table("builtin:circle_r1.25_T22"))
    assert default_start(big) == pytest.approx((1.0, 0.0, math.pi / 2))


def test_the_frame_rotation_turns_the_pose_the_daemon_sees() -> None:
    lab = (0.0, 0.4, math.pi)  # robot 2 of 4: the single start turned by pi/2
    position, orientation = motive_pose(_pose(lab), 0.12)
    assert GroundProjection().project(position, orientation) == pytest.approx(_pose(lab))
    turned = GroundProjection(frame_rotation_rad=-math.pi / 2).project(position, orientation)
    assert turned is not None
    assert (turned.x_m, turned.y_m, turned.theta_rad) == pytest.approx(START)


def test_the_config_key_reaches_the_driver_through_the_url(tmp_path: Path) -> None:
    plan = plan_fleet(2, "follow", table=TABLE, start_pose=START)[1]
    config = write_robot_config(
        tmp_path / "r.toml", plan, ("kobuki:///dev/null", "natnet://127.0.0.1:1510?body=2"),
        tmp_path / "z.json5", FleetRunParams(duration_s=3.0),
    )  # fmt: skip
    assert config.daemon.robot_id == "qbot2" and config.run.max_duration_s == 3.0
    options = options_for_url(config.drivers.pose, NatNetOptions(), "natnet")
    assert options.rigid_body_id == 2
    assert options.frame_rotation_rad == pytest.approx(-math.pi)


def _pose(p: tuple[float, float, float]) -> Pose2D:
    return Pose2D(*p)


def test_sim_id_sets_the_single_robots_id(tmp_path: Path) -> None:
    """``qbotd sim --id NAME`` reaches ``[daemon] robot_id`` (checked before anything starts)."""
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "sim", "--id", "bad id", "--no-record"],
        capture_output=True, text=True, timeout=30, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2 and "daemon.robot_id" in proc.stderr, proc.stderr


def test_a_non_finite_frame_rotation_is_refused_by_its_key() -> None:
    with pytest.raises(DriverOptionError, match=r"natnet\.frame_rotation_rad"):
        NatNetOptions(frame_rotation_rad=math.inf).check("natnet")
