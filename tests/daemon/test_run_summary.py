"""The run summary against the in-process plant: the path length does not add up pose noise,
and a run that did not finish reports no settle time."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.plant_driver import PlantBase, PlantPoseSource
from qbotd.config import Config, ConfigError, parse_config
from qbotd.control.modes import ACTIVE_MODES, Mode
from qbotd.control.table_source import open_table
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.summary import RunSummary, path_length_m

DT_S = 0.01
X0 = Pose2D(0.4, 0.0, math.pi / 2)  # the thesis's default start


@dataclasses.dataclass(frozen=True)
class Run:
    summary: RunSummary
    true_path_m: float
    mode: Mode


def run_on_plant(
    noise_m: float, *, config: Config | None = None, fault_at_s: float | None = None
) -> Run:
    """The daemon's tick against the exact plant on a virtual clock, the pose seen through
    seeded Gaussian noise; the true path is the plant's own track at every step."""
    config = config or Config()
    config = dataclasses.replace(
        config,
        daemon=dataclasses.replace(config.daemon, rate_hz=1.0 / DT_S, busy_wait_s=0.0),
        run=dataclasses.replace(config.run, start_on="command"),
    )
    now = [0.0]
    plant = DiffDrivePlant(PlantParams(wheel_base_m=config.run.wheel_base_m), pose=X0)
    source = PlantPoseSource(plant, noise_m=noise_m, seed=7, clock=lambda: now[0])
    daemon = Daemon(config, open_table("builtin:circle_r0.5_T9"), PlantBase(plant), source)
    assert daemon.apply_now(Request("start", check_gate=False), 0.0) is None
    track = [(X0.x_m, X0.y_m)]
    for k in range(int(40.0 / DT_S)):  # bounded: the table lasts 27 s
        now[0] = k * DT_S
        if fault_at_s is not None and now[0] >= fault_at_s:
            source.blind_until_s = math.inf  # tracking lost for good: a pose fault
        daemon.tick(now[0])
        if daemon.mode not in ACTIVE_MODES:
            break
        pose = plant.step(DT_S).pose
        track.append((pose.x_m, pose.y_m))
    assert daemon.summary is not None and daemon.mode not in ACTIVE_MODES
    xy = np.array(track)
    true_m = float(np.hypot(*np.diff(xy, axis=0).T).sum())  # exact steps, no noise
    return Run(daemon.summary, true_m, daemon.mode)


@pytest.mark.parametrize(("noise_m", "rel"), [(0.003, 0.01), (0.01, 0.03)])
def test_path_length_does_not_add_up_pose_noise(noise_m: float, rel: float) -> None:
    run = run_on_plant(noise_m)
    assert run.mode is Mode.FINISHED
    # before the fix: 16.4 m for 9.3 m at 0.003 (qbotd sim: 16.7 m), 47.6 m at 0.01;
    # on the filtered pose and decimated: 0.2 % short at 0.003 (issue 12 asks 1 %)
    assert run.summary.path_length_m == pytest.approx(run.true_path_m, rel=rel)


def test_the_odometer_of_simulate_matches_the_truths_within_a_percent() -> None:
    # Through the real command: the default case at 3 mm of mocap noise.
    out = subprocess.run(
        [sys.executable, "-m", "qbotd", "simulate", "--table", "builtin:circle_r0.5_T9",
         "--x0=0.4,0,1.5708", "--pose-noise", "0.003", "--json"],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    summary = json.loads(out.stdout)
    assert summary["truth_path_length_m"] == pytest.approx(9.32, abs=0.01)
    assert summary["path_length_m"] == pytest.approx(summary["truth_path_length_m"], rel=0.01)


def test_path_length_without_noise_is_the_track_length() -> None:
    run = run_on_plant(0.0)
    assert run.true_path_m == pytest.approx(9.3, abs=0.2)
    # the chord's shortfall at the 0.1 m floor on r = 0.5 m: floor^2 / (24 r^2) = 0.17 %
    assert run.summary.path_length_m == pytest.approx(run.true_path_m, rel=0.005)


def test_the_path_floor_comes_from_the_config() -> None:
    xy = np.array([[0.0, 0.0], [0.04, 0.0], [0.0, 0.0], [0.04, 0.0], [0.2, 0.0]])
    assert path_length_m(xy, floor_m=0.01) == pytest.approx(0.28)
    assert path_length_m(xy, floor_m=0.1) == pytest.approx(0.2)  # the jitter is not counted
    fine = parse_config({"run": {"path_floor_m": 0.001}, "filter": {"enabled": False}})
    assert fine.run.path_floor_m == 0.001
    noisy = run_on_plant(0.003, config=fine)  # a floor below the raw noise counts the noise
    assert noisy.summary.path_length_m > 1.2 * noisy.true_path_m
    # the pose filter removes most of that noise before the summary sees it
    filtered = run_on_plant(0.003, config=fine.replace(filter__enabled=True))
    assert filtered.summary.path_length_m < noisy.summary.path_length_m
    with pytest.raises(ConfigError, match="run.path_floor_m"):
        parse_config({"run": {"path_floor_m": 0.0}})


def test_a_faulted_run_reports_no_settle_time() -> None:
    finished = run_on_plant(0.0)
    assert finished.summary.settle_time_s is not None  # it does settle, long before 20 s
    assert finished.summary.settle_time_s < 20.0
    faulted = run_on_plant(0.0, fault_at_s=22.0)
    assert faulted.mode is Mode.FAULT
    assert faulted.summary.settle_time_s is None
    assert faulted.summary.rms_position_error_m is None
    assert faulted.summary.duration_s == pytest.approx(22.0, abs=0.5)
