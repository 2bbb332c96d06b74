"""The acceptance chain through the real processes: ``qbotd sim`` with a robot 1.2x fast
and 0.1 s of firmware latency, recorded; ``qbotd calibrate`` on the recording; the same sim
with the calibration it wrote. And what the Kobuki link adds to the actuation latency."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.calibration.link import link_delays_s, link_latency_s

pytestmark = [pytest.mark.system, pytest.mark.timing]  # real-time runs on the world simulator

# Issue 11's acceptance case; 12 s of it (a lap and a third) keeps CI's timing part short:
# the whole 27 s run calibrates and settles the same (the lead's acceptance runs).
IMPERFECT = ["--speed-scale", "1.2", "--kobuki-latency", "0.1", "--pose-noise", "0.001",
             "--angle-noise", "0.0087", "--drop", "0.02", "--duration", "12"]  # fmt: skip
# What the test checks does not depend on it, but a shared two-core machine can starve the
# simulator for over the default 100 ms of base silence (tests/system/conftest.py).
LENIENT = "[safety]\nfeedback_timeout_s = 0.5\n"


def qbotd(*args: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "qbotd", *args], capture_output=True,
                          text=True, timeout=timeout_s, check=False)  # fmt: skip


def sim(tmp_path: Path, config: str, *extra: str) -> dict[str, Any]:
    path = tmp_path / f"base-{len(list(tmp_path.glob('base-*.toml')))}.toml"
    path.write_text(config)
    done = qbotd("sim", *IMPERFECT, "--json", "--no-telemetry", "--config", str(path), *extra)
    summary: dict[str, Any] = json.loads(done.stdout)
    assert summary["mode"] == "finished" and not summary["faults"], (summary, done.stderr[-2000:])
    return summary


def test_the_link_adds_a_firmware_tick_or_so(tmp_path: Path) -> None:
    """Measured on the idle 2-core machine (40 steps each): with no firmware latency the
    link adds 12 ms on average (the firmware reads its port once per 20 ms tick: 0 to 20 ms,
    plus the driver's thread and the pty); with 0.1 s, 24.6 ms (median 20 ms: a command's
    due time falls between two firmware ticks and waits for the later one)."""
    plain = link_delays_s(tmp_path, 0.0)
    assert len(plain) >= 35 and 0.004 < statistics.mean(plain) < 0.04
    assert link_latency_s(tmp_path, 0.1) == pytest.approx(0.022, abs=0.015)


def test_calibrate_a_recorded_sim_then_run_with_it(tmp_path: Path) -> None:
    recording = tmp_path / "R.rrd"
    first = sim(tmp_path, LENIENT, "--record", str(recording))
    cal = tmp_path / "cal.toml"
    done = qbotd("calibrate", str(recording), "--out", str(cal), "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    effective = first.get("effective_actuation_latency_s")
    if effective is None:  # the world helper's summary figure; else measured here
        effective = 0.1 + link_latency_s(tmp_path, 0.1)
    print(f"calibrated: speed_scale {result['speed_scale']:.4f} +- "
          f"{result['speed_scale_sigma']:.4f}, actuation latency "
          f"{result['actuation_latency_s']:.4f} +- {result['actuation_latency_s_sigma']:.4f} s "
          f"(effective {effective:.4f} s), pose latency {result['pose_latency_s']:.4f} s")  # fmt: skip
    assert result["speed_scale"] == pytest.approx(1.2, rel=0.02)
    assert result["actuation_latency_s"] == pytest.approx(effective, abs=0.02)
    second = sim(tmp_path, LENIENT + cal.read_text())
    print("with the calibration:", {k: second.get(k) for k in (
        "settle_time_s", "rms_position_error_m", "truth_settle_time_s",
        "truth_rms_cross_track_m")})  # fmt: skip
    assert second["settle_time_s"] is not None  # it settles (1 cm, 0.02 rad) and stays
