"""The world simulator's imperfection flags and logs: real pty, real UDP on loopback."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drivers.hal import Pose2D
from drivers.kobuki.commands import BaseControl, encode_packet
from drivers.sim.__main__ import parse_args
from drivers.sim.world import WorldParams, WorldSim
from qbotd.sim.plant_flags import PLANT_FLAGS
from qbotd.sim.world_truth import read_floats

START = Pose2D(0.4, 0.0, math.pi / 2)


def test_every_plant_flag_reaches_the_world(tmp_path: Path) -> None:
    values = {"--speed-scale": 1.2, "--omega-scale": 0.9, "--kobuki-latency": 0.1,
              "--pose-noise": 0.001, "--angle-noise": 0.0087, "--drop": 0.02,
              "--start-delay": 0.3, "--bump-period": 2.0}  # fmt: skip
    assert set(values) == {f.flag for f in PLANT_FLAGS}
    args = parse_args(["--link", str(tmp_path / "k"), *(f"{k}={v}" for k, v in values.items())])
    got = {f.flag: getattr(args, f.dest) for f in PLANT_FLAGS}
    assert got == values
    assert parse_args(["--link", "k", "--actuation-latency", "0.2"]).kobuki_latency == 0.2  # the old name
    proc = subprocess.run([sys.executable, "-m", "drivers.sim", "--link", "k", "--drop", "1"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2 and "--drop must be < 1" in proc.stderr


def _wait_rows(world: WorldSim, rows: int, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and (world._track is None or len(world._track) < rows):
        time.sleep(0.02)


def test_the_world_logs_its_truth_and_the_firmwares_pickups(tmp_path: Path) -> None:
    truth, pickups = tmp_path / "truth.f64", tmp_path / "pickups.f64"
    params = WorldParams(link_path=str(tmp_path / "kobuki"), start_pose=START,
                         truth_log=str(truth), pickup_log=str(pickups))  # fmt: skip
    before = time.monotonic()
    world = WorldSim(params)
    world.start()
    try:
        assert world.device_path is not None
        # the truth before the command: Motive's thread may start late on a busy machine
        _wait_rows(world, 1)
        fd = os.open(world.device_path, os.O_RDWR | os.O_NOCTTY)
        try:
            # 30 frames after the command (start() waits for the pacer: frames came meanwhile)
            sent_at = len(world._track) if world._track is not None else 0
            os.write(fd, encode_packet(BaseControl(0, 0), BaseControl(120, -450)))  # read at once
            _wait_rows(world, sent_at + 30)
        finally:
            os.close(fd)
    finally:
        world.stop()
    after = time.monotonic()
    rows = read_floats(truth, 4)
    assert len(rows) >= 30
    assert np.all(np.diff(rows[:, 0]) > 0.0) and before <= rows[0, 0] and rows[-1, 0] <= after
    taken = read_floats(pickups, 3)
    assert len(taken) == 1 and before <= taken[0, 0] <= after
    assert taken[0, 1:].tolist() == [120.0, -450.0]  # the last one read wins
    still = rows[rows[:, 0] <= taken[0, 0]]
    assert len(still) and np.allclose(still[:, 1:], [START.x_m, START.y_m, START.theta_rad])
    assert rows[-1, 2] > START.y_m  # then it drove off (forward is +y here)


@pytest.mark.parametrize("period_s", [0.0, 10.0])
def test_bumps_kick_the_measured_pose_not_the_truth(tmp_path: Path, period_s: float) -> None:
    world = WorldSim(WorldParams(link_path=str(tmp_path / "k"), start_pose=START,
                                 bump_period_s=period_s, bump_duration_s=5.0))  # fmt: skip
    world._start_s = time.monotonic()  # as start() sets it: inside the first bump
    measured = world._measured_pose()
    assert world.truth() == START
    if period_s:  # 5 mm to the left of the heading (-x here), 0.02 rad
        assert (measured.x_m, measured.y_m, measured.theta_rad) == pytest.approx(
            (START.x_m - 0.005, START.y_m, START.theta_rad + 0.02)
        )
    else:
        assert measured == START
