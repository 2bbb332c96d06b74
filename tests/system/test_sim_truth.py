"""``qbotd sim`` judged on the world's true pose: the truth figures and the effective
actuation latency beside the daemon's measured figures (real pty, real UDP on loopback)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

TRUTH_KEYS = ("truth_settle_time_s", "truth_rms_cross_track_m", "truth_rms_along_track_m",
              "truth_max_position_error_m", "truth_path_length_m", "effective_actuation_latency_s")  # fmt: skip


@pytest.mark.system
@pytest.mark.timing
def test_sim_reports_the_truth_and_the_effective_latency(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text("[safety]\nfeedback_timeout_s = 0.5\n")  # a starved simulator is not the point here
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "sim", "--duration", "9", "--speed-scale", "1.2", "--kobuki-latency", "0.05",
         "--no-telemetry", "--no-record", "--json", "--config", str(base)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    assert out["mode"] == "finished", out
    assert all(out[k] is not None for k in TRUTH_KEYS if k != "truth_settle_time_s"), out
    assert out["truth_settle_time_s"] is None  # 1.2x uncorrected: a steady offset
    assert out["truth_rms_cross_track_m"] > 0.02, out  # about 50 mm in-process
    # the measured track is the true one seen through the mocap: the same length
    assert out["path_length_m"] == pytest.approx(out["truth_path_length_m"], rel=0.03)
    # configured 50 ms plus the link's own: the wait for the firmware's 20 ms pickup and
    # its longer hold, 5 to 15 ms by construction (measured 5.7 to 14 ms on a loaded VM)
    assert 0.05 <= out["effective_actuation_latency_s"] <= 0.05 + 0.025, out


@pytest.mark.system
def test_a_run_that_never_ran_still_has_the_truth_keys(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text("[safety]\nfeedback_timeout_s = 0.5\n[run]\nmotion_timeout_s = 1.0\n")
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "sim", "--start-delay", "5", "--no-telemetry", "--no-record", "--json",
         "--config", str(base)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 1, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    assert out["mode"] == "fault" and "did not move" in out["reason"], out  # the late start
    assert all(out[k] is None for k in TRUTH_KEYS if k != "truth_path_length_m"), out
    assert out["truth_path_length_m"] == 0.0
