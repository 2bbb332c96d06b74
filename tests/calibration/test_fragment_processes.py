"""The fragment ``qbotd calibrate`` writes, as it is, as the --config of ``qbotd simulate``,
``qbotd sim`` and ``qbotd run`` (real processes); in ``run`` its correction is the one the
law applies (read back from the run's recording)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from qbotd.config import load_config, parse_config
from qbotd.recording import has_footer
from tests.calibration.support import record_run
from tests.calibration.test_corrections import corrections_in
from tests.recording.support import wait_until
from tests.system.conftest import Spawn, client_when_up, wait_status

pytestmark = pytest.mark.system


def qbotd(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "qbotd", *args], capture_output=True,
                          text=True, timeout=120, check=False, cwd=cwd)  # fmt: skip


@pytest.fixture
def fragment(tmp_path: Path) -> Path:
    """A calibration of a recorded robot 1.15x fast with 60 ms of latency."""
    path = tmp_path / "robot.rrd"
    config = parse_config({"plant": {"forward_speed_scale": 1.15, "actuation_latency_s": 0.06,
                                     "pose_noise_m": 0.001, "seed": 4}})  # fmt: skip
    record_run(path, config)
    out = tmp_path / "cal.toml"
    done = qbotd("calibrate", str(path), "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


def test_simulate_takes_it(fragment: Path) -> None:
    done = qbotd("simulate", "--table", "builtin:circle_r0.5_T9", "--config", str(fragment),
                 "--json")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["mode"] == "finished"


@pytest.mark.timing  # a real-time second on the world simulator
def test_sim_takes_it(fragment: Path) -> None:
    done = qbotd("sim", "--config", str(fragment), "--duration", "1", "--no-telemetry",
                 "--no-record", "--json")  # fmt: skip
    summary = json.loads(done.stdout)  # a run, whatever a loaded machine made of it
    assert summary["mode"] in ("finished", "fault"), done.stderr
    assert "Traceback" not in done.stderr and "config" not in done.stderr.lower()


def test_run_takes_it_and_applies_it(fragment: Path, spawn: Spawn, tmp_path: Path) -> None:
    """``qbotd run --config cal.toml``: the fragment alone (the in-process plant, telemetry
    on its default tcp/127.0.0.1:7447); a run started and stopped by qbotctl is recorded
    with the fragment's v_correction in its commands."""
    expected = load_config(fragment).run.v_correction
    robot = spawn("run", "--config", str(fragment), name="robot", cwd=fragment.parent)
    try:
        c = client_when_up(7447, wait_s=30.0)
    except Exception:  # noqa: BLE001 - the default port may be another test's
        if "address" in robot.stderr().lower() and "use" in robot.stderr().lower():
            pytest.skip("tcp/127.0.0.1:7447 is taken by another process")
        raise
    qbotctl = [sys.executable, "-m", "qbotd.cli.qbotctl", "--connect", "tcp/127.0.0.1:7447"]
    with c:
        wait_status(c, lambda s: s.get("mode") == "idle", 30.0)
        started = subprocess.run([*qbotctl, "start"], capture_output=True, text=True,
                                 timeout=30, check=False)  # fmt: skip
        assert started.returncode == 0, started.stdout + started.stderr
        wait_status(c, lambda s: s.get("mode") == "running", 10.0)
        time.sleep(1.0)  # a second of the run to record
        stopped = subprocess.run([*qbotctl, "stop"], capture_output=True, text=True,
                                 timeout=30, check=False)  # fmt: skip
        assert stopped.returncode == 0, stopped.stdout + stopped.stderr
    runs = fragment.parent / "runs"
    assert wait_until(lambda: any(has_footer(p) for p in runs.glob("*.rrd")), 30.0, 0.1)
    path = next(p for p in runs.glob("*.rrd") if has_footer(p))
    # within 0.005, not exactly: with latency compensation the law acts on the pose
    # predicted ahead, while the recording holds the error and gain at the tick
    assert corrections_in(path, "builtin:circle_r0.5_T9") == pytest.approx(expected, abs=0.005)
    assert expected == pytest.approx(1 / 1.15, abs=0.005)
