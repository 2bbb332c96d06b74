"""One flag per [plant] key on sim and simulate, flag over config, every key with an effect."""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from drivers.hal import Pose2D
from gains import GainTable
from qbotd.config import ConfigError, PlantSection, parse_config
from qbotd.control.table_source import open_table
from qbotd.sim.inprocess import simulate
from qbotd.sim.plant_flags import PLANT_FLAGS, plant_from_args, world_arguments

# PlantSection keywords (Any: each flag's key names a float field, which mypy cannot see
# through a key chosen at run time)
CHANGED: dict[str, Any] = {"forward_speed_scale": 1.2, "omega_scale": 0.9, "actuation_latency_s": 0.1,
           "pose_noise_m": 0.001, "angle_noise_rad": 0.0087, "drop_fraction": 0.02,
           "start_delay_s": 0.3, "bump_period_s": 2.0}  # fmt: skip
IN_PROCESS = [f.key for f in PLANT_FLAGS if f.in_process]


def qbotd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "qbotd", *args], capture_output=True, text=True, timeout=90)


def test_every_plant_key_has_a_flag_or_is_the_pose_or_seed() -> None:
    keys = {f.name for f in dataclasses.fields(PlantSection)}
    assert keys == {f.key for f in PLANT_FLAGS} | {"start_pose", "seed"}
    assert set(CHANGED) == {f.key for f in PLANT_FLAGS}


def test_a_flag_wins_over_its_key_and_an_absent_one_leaves_it() -> None:
    config = PlantSection(forward_speed_scale=1.1, pose_noise_m=0.002)
    args = argparse.Namespace(speed_scale=1.2, pose_noise=None, drop=0.05)
    merged = plant_from_args(config, args)
    assert (merged.forward_speed_scale, merged.pose_noise_m, merged.drop_fraction) == (1.2, 0.002, 0.05)
    with pytest.raises(ConfigError, match=r"^plant\.drop_fraction: must be in \[0, 1\)"):
        plant_from_args(config, argparse.Namespace(drop=1.0))
    with pytest.raises(ConfigError, match=r"^plant\.omega_scale: must be in \(0, 2\]"):
        plant_from_args(config, argparse.Namespace(omega_scale=3.0))


@pytest.mark.parametrize("key", sorted(CHANGED))
def test_every_key_reaches_the_world_simulator_as_its_flag(key: str) -> None:
    flag = next(f.flag for f in PLANT_FLAGS if f.key == key)
    plain = world_arguments(PlantSection())
    changed = world_arguments(dataclasses.replace(PlantSection(), **{key: CHANGED[key]}))
    assert f"{flag}={CHANGED[key]!r}" in changed and f"{flag}={CHANGED[key]!r}" not in plain
    assert world_arguments(PlantSection(seed=3))[1] == "--seed=3"
    pose = world_arguments(PlantSection(), x0=Pose2D(-0.5, 0.0, -1.5708))[0]
    assert pose == "--x0=-0.5,0.0,-1.5708"  # one word: a negative pose is not an option


@pytest.fixture(scope="module")
def short_table() -> GainTable:
    return open_table("builtin:circle_r0.5_T9")


def summary_of(table: GainTable, plant: dict[str, Any]) -> dict[str, Any]:
    result = simulate(table, None, config=parse_config({"plant": plant}))
    assert result.summary is not None and result.truth is not None, result.reason
    return {**result.summary.to_dict(), **result.truth.to_dict()}


@pytest.mark.parametrize("key", IN_PROCESS)
def test_every_in_process_key_changes_the_simulated_run(short_table: GainTable, key: str) -> None:
    baseline, changed = summary_of(short_table, {}), summary_of(short_table, {key: CHANGED[key]})
    differs = [k for k in ("max_position_error_m", "truth_rms_cross_track_m", "truth_rms_along_track_m",
                           "truth_max_position_error_m", "path_length_m") if changed[k] != baseline[k]]  # fmt: skip
    assert differs, key


def test_without_imperfections_the_truth_is_the_measurement(short_table: GainTable) -> None:
    figures = summary_of(short_table, {})
    assert figures["settle_time_s"] == pytest.approx(3.61, abs=0.05)  # Table 2
    assert figures["truth_settle_time_s"] == figures["settle_time_s"]
    assert figures["truth_max_position_error_m"] == pytest.approx(figures["max_position_error_m"])
    assert figures["effective_actuation_latency_s"] == 0.0


def test_the_uncorrected_thesis_robot_is_50_mm_off_across_the_track(short_table: GainTable) -> None:
    figures = summary_of(short_table, {"forward_speed_scale": 1.2})
    assert figures["truth_settle_time_s"] is None
    assert 0.04 < figures["truth_rms_cross_track_m"] < 0.06  # the "about 50 mm"


def test_the_commands_take_the_same_flags() -> None:
    sim, simulate_help = qbotd("sim", "--help").stdout, qbotd("simulate", "--help").stdout
    world = subprocess.run([sys.executable, "-m", "drivers.sim", "--help"], capture_output=True, text=True, timeout=60).stdout
    for f in PLANT_FLAGS:
        assert f.flag in sim and f.flag in world, f.flag
        assert (f.flag in simulate_help) == f.in_process, f.flag


def test_simulate_flag_over_config(tmp_path: Path) -> None:
    config = tmp_path / "plant.toml"
    config.write_text("[plant]\nforward_speed_scale = 1.1\nangle_noise_rad = 0.005\n")
    base = ["simulate", "--table", "builtin:circle_r0.5_T9", "--json"]
    by_flag = qbotd(*base, "--speed-scale", "1.2", "--angle-noise", "0.005")
    by_both = qbotd(*base, "--config", str(config), "--speed-scale", "1.2")
    by_config = qbotd(*base, "--config", str(config))
    assert json.loads(by_flag.stdout) == json.loads(by_both.stdout) != json.loads(by_config.stdout)
    bad = qbotd(*base, "--drop", "1")
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "qbotd simulate: plant.drop_fraction: must be in [0, 1) (the share of mocap frames lost)"
    ]
