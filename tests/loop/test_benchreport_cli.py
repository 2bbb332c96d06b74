"""``qbotd bench`` through the real process: one short run, every figure present, bad windows."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def qbotd_bench(*args: str, timeout_s: float = 180.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "qbotd", "bench", *args],
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )


@pytest.mark.system
@pytest.mark.slow
# Timing: wall-clock windows. Beside another test worker the flood's last status query used
# to time out; likely cause: it waited behind the flood's own queries. The flood now fits its
# window and counts ticks from the state messages (qbotd.telemetry.flood); passed 3 of 3
# beside two CPU hogs at issue 10's fourth stop.
@pytest.mark.timing
def test_one_short_run_reports_every_figure() -> None:
    proc = qbotd_bench(
        "--cpu-seconds", "2", "--latency-seconds", "2", "--flood-seconds", "1", "--quick",
        "--json",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads(proc.stdout)
    job = doc["job"]
    assert "error" not in job, job
    assert job["summary"]["mode"] == "finished", job["summary"]
    labels = {p["process"]: p for p in job["cpu"]}
    assert set(labels) == {"daemon", "world", "standby"}  # standby: the firmware's pacer
    assert 0.0 < job["job_cores"] < 2.0
    # the daemon's threads carry their names (drivers.threads.NamedThread)
    assert {"kobuki-rx", "natnet-client", "qbotd-recording"} <= set(labels["daemon"]["threads"])
    # the world measured is the simulator itself (once a short-lived child was taken for it)
    assert {"kobuki-firmware", "motive-sim"} <= set(labels["world"]["threads"])
    assert labels["standby"]["cores"] < 0.5
    assert job["recording_bytes_per_tick"] > 0
    for part in ("recording", "natnet", "kobuki", "tick", "host"):
        assert "error" not in doc[part], (part, doc[part])
    host = doc["host"]  # the yardstick: the same work after a sleep costs more, never less
    assert host["work_after_sleep_s"] > 0.0 and host["work_back_to_back_s"] > 0.0
    assert host["work_after_spin_s"] > 0.0
    assert host["cold_factor"] == host["work_after_sleep_s"] / host["work_back_to_back_s"]
    assert 0.0 < host["idle_thread_cores"] < 1.0
    assert host["wake_cost_s"] == pytest.approx(host["idle_thread_cores"] * 0.01)
    assert host["event_wake_cost_s"] == pytest.approx(host["woken_thread_cores"] * 0.01)
    assert 0.0 < host["woken_thread_cores"] < 1.0
    # wakes: the loop's thread wakes at least once a tick (100 Hz; twice with the warm-up)
    assert labels["daemon"]["thread_wakes_hz"]["main"] > 50.0
    assert job["job_wakes_hz"] == pytest.approx(sum(p["wakes_hz"] for p in job["cpu"]))
    assert job["wake_floor_cores"] == pytest.approx(job["job_wakes_hz"] * host["wake_cost_s"])
    floor = job["event_wake_floor_cores"]
    assert floor == pytest.approx(job["job_wakes_hz"] * host["event_wake_cost_s"])
    assert "error" not in job["latency"] and "error" not in job["flood"]
    assert job["flood"]["requested_s"] == 1.0 and 0.5 <= job["flood"]["seconds"] <= 1.0
    assert doc["tick"]["back_to_back_p50_s"] > 0.0
    assert "CPU over 2 s" in proc.stderr  # progress on stderr


@pytest.mark.parametrize(
    "args",
    [
        ["--cpu-seconds", "0"],
        ["--cpu-seconds", "30"],
        ["--cpu-seconds", "10", "--latency-seconds", "10", "--flood-seconds", "10"],
        ["--latency-seconds", "-1"],
    ],
)
def test_windows_that_do_not_fit_exit_2(args: list[str]) -> None:
    proc = qbotd_bench(*args, timeout_s=60.0)
    assert proc.returncode == 2 and "qbotd bench:" in proc.stderr, proc.stderr


def test_help_explains() -> None:
    proc = qbotd_bench("--help", timeout_s=60.0)
    assert proc.returncode == 0
    for word in ("--cpu-seconds", "--flood-seconds", "--json"):
        assert word in proc.stdout
