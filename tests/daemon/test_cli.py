"""The qbotd command line: help, bad configuration, and drivers that are not there."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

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


LONG_ID = "a" * 300
BAD_CONFIGS = {
    "long-id": (f'[daemon]\nrobot_id = "{LONG_ID}"\n', "daemon.robot_id: must be 1-64 ASCII"),
    "non-ascii-id": ('[daemon]\nrobot_id = "robôt"\n', "daemon.robot_id: must be 1-64 ASCII"),
    "negative-seed": ("[plant]\nseed = -1\n", "plant.seed: must be >= 0"),
}


@pytest.mark.parametrize("command", ["run", "sim"])
@pytest.mark.parametrize("case", list(BAD_CONFIGS))
def test_bad_ids_and_seeds_are_one_line_naming_the_key(tmp_path: Path, command: str, case: str) -> None:
    text, message = BAD_CONFIGS[case]
    config = tmp_path / "bad.toml"
    config.write_text(text + "[telemetry]\nlisten = [\"tcp/127.0.0.1:0\"]\n")
    proc = qbotd(command, "--config", str(config), timeout=30)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(config) in lines[0], proc.stderr
    assert LONG_ID not in lines[0]


NEGATIVE_POSE = "-0.5,0,-1.5708"


def pose_forms(flag: str = "--x0") -> list[list[str]]:
    return [[flag, NEGATIVE_POSE], [f"{flag}={NEGATIVE_POSE}"]]


@pytest.mark.parametrize("form", pose_forms(), ids=["separate", "equals"])
def test_simulate_takes_a_negative_pose_in_both_forms(form: list[str]) -> None:
    proc = qbotd("simulate", "--table", "builtin:circle_r0.5_T9", *form, "--dt", "0.05", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["mode"] == "finished"
    # started 1 m behind the reference's (0.5, 0), facing away: the error starts at 1 m
    assert summary["max_position_error_m"] >= 0.99


@pytest.mark.parametrize("form", pose_forms(), ids=["separate", "equals"])
def test_world_simulator_takes_a_negative_pose_in_both_forms(tmp_path: Path, form: list[str]) -> None:
    truth = _ask_simulator(["drivers.sim", "--link", str(tmp_path / "kobuki"), *form], "truth\nquit\n")
    assert (truth["x"], truth["y"], truth["theta"]) == pytest.approx((-0.5, 0.0, -1.5708), abs=1e-3)


@pytest.mark.system
@pytest.mark.parametrize("form", pose_forms(), ids=["separate", "equals"])
def test_sim_takes_a_negative_pose_in_both_forms(tmp_path: Path, form: list[str]) -> None:
    base = tmp_path / "base.toml"
    base.write_text("[safety]\nfeedback_timeout_s = 0.5\n")  # a starved simulator is not the point here
    proc = qbotd("sim", *form, "--duration", "1", "--no-telemetry", "--no-record", "--json", "--config", str(base), timeout=90)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout)
    assert summary["mode"] == "finished", summary
    assert summary["max_position_error_m"] >= 0.95  # started 1 m from the reference's start


@pytest.mark.parametrize("form", pose_forms("--pose"), ids=["separate", "equals"])
def test_kobuki_simulator_takes_a_negative_pose_in_both_forms(tmp_path: Path, form: list[str]) -> None:
    status = _ask_simulator(["drivers.kobuki.mock", "--link", str(tmp_path / "kobuki"), *form], "status\n")
    assert status["pose"] == pytest.approx([-0.5, 0.0, -1.5708], abs=1e-3)


@pytest.mark.system
def test_sim_applies_the_configs_plant_section(tmp_path: Path) -> None:
    config = tmp_path / "plant.toml"
    config.write_text("[safety]\nfeedback_timeout_s = 0.5\n[plant]\nstart_pose = [0.45, 0.0, 1.5707963267948966]\nseed = 3\n")
    proc = qbotd("sim", "--duration", "1", "--no-telemetry", "--no-record", "--json", "--config", str(config), timeout=90)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout)
    # 0.05 m from the reference's start (the default start, 0.4, would be 0.1 m)
    assert summary["mode"] == "finished" and 0.04 < summary["max_position_error_m"] < 0.07, summary


@pytest.mark.parametrize("form", pose_forms(), ids=["separate", "equals"])
def test_qbotctl_start_takes_a_negative_pose_in_both_forms(form: list[str]) -> None:
    import socket

    with socket.socket() as sock:  # a port nobody serves: no daemon can answer
        sock.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{sock.getsockname()[1]}"
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd.cli.qbotctl", "--connect", endpoint, "--timeout", "0.3", "start", *form],
        capture_output=True, text=True, timeout=60,
    )
    assert "expected one argument" not in proc.stderr and "usage:" not in proc.stderr, proc.stderr
    assert proc.returncode != 2, proc.stderr


def _ask_simulator(module_args: list[str], request: str) -> Any:
    """Start ``python -m MODULE ARGS``, wait for READY, send one stdin request, return its
    JSON answer; the process is ended whatever happens."""
    cmd = [sys.executable, "-m", *module_args]
    with subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as proc:
        assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
        try:
            ready = proc.stdout.readline()  # bounded: the process exits (EOF) on a bad argument
            assert ready.startswith("READY "), (ready, proc.stderr.read() if proc.poll() is not None else "")
            proc.stdin.write(request)
            proc.stdin.flush()
            return json.loads(proc.stdout.readline())
        finally:
            if proc.poll() is None:
                proc.terminate()
            proc.wait(timeout=10)
