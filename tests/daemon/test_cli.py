"""The qbotd command line: help, bad configuration, and drivers that are not there."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


def qbotd(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "qbotd", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("command", [[], ["run"], ["sim"], ["simulate"], ["stop-base"]])
def test_help(command: list[str]) -> None:
    proc = qbotd(*command, "--help")
    assert proc.returncode == 0 and "usage: qbotd" in proc.stdout


def test_bad_configs_exit_2(tmp_path: Path) -> None:
    proc = qbotd("run", "--config", str(tmp_path / "missing.toml"))
    assert proc.returncode == 2 and "no such configuration file" in proc.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[safety]\nmocap_timout_s = 1\n")
    proc = qbotd("run", "--config", str(bad))
    assert proc.returncode == 2 and "safety.mocap_timout_s: unknown key" in proc.stderr
    bad.write_text('[run]\ntable = "nope.npz"\n')
    proc = qbotd("run", "--config", str(bad))
    assert proc.returncode == 2 and "no such gain-table file" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_missing_kobuki_is_a_startup_error(tmp_path: Path) -> None:
    config = tmp_path / "robot.toml"
    config.write_text(
        f'pose_source = "odometry"\ndrive_sink = "kobuki"\n[kobuki]\nport = "{tmp_path / "absent"}"\n'
        "connect_timeout_s = 0.5\n[telemetry]\nenabled = false\n"
    )
    proc = qbotd("run", "--config", str(config))
    assert proc.returncode == 1
    assert "cannot start: no Kobuki feedback" in proc.stderr and "Traceback" not in proc.stderr


def test_missing_motive_is_a_startup_error_with_a_diagnosis(tmp_path: Path) -> None:
    from drivers.hal import Pose2D
    from drivers.sim.world import WorldParams, WorldSim

    with WorldSim(WorldParams(link_path=str(tmp_path / "kobuki"), start_pose=Pose2D(0.4, 0.0, 1.57))) as world:
        config = tmp_path / "robot.toml"
        config.write_text(
            f'pose_source = "natnet"\ndrive_sink = "kobuki"\n[kobuki]\nport = "{tmp_path / "kobuki"}"\n'
            "[natnet]\ncommand_port = 9\nconnect_timeout_s = 1.0\n[telemetry]\nenabled = false\n"
        )
        proc = qbotd("run", "--config", str(config))
        assert world.firmware.active_command().speed_mmps == 0
    assert proc.returncode == 1
    assert "no NatNet server info" in proc.stderr and "Traceback" not in proc.stderr
