"""Recordings of real ``qbotd sim`` runs: a completed run verifies; a SIGKILLed run keeps all
but its last second and is repaired by one command or by the daemon's next start."""

from __future__ import annotations

import math
import os
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import rerun.chunk

from qbotd.analysis.export import run_table
from qbotd.recording import has_footer, verify_rrd
from tests.system.conftest import (
    Spawn,
    StateLog,
    client,
    free_port,
    plant_config,
    python_m,
    sim_args,
    wait_status,
)

pytestmark = pytest.mark.system

TIMELINE = "trajectory_time"


def last_trajectory_time_s(path: Path) -> float:
    """The latest trajectory time of any per-tick data in the file (rerun's own reader)."""
    latest = 0.0
    for chunk in rerun.chunk.RrdReader(path).stream():
        if TIMELINE in chunk.timeline_names and str(chunk.entity_path) == "/xy/actual":
            column = chunk.to_record_batch().column(TIMELINE).cast("int64")  # ns
            latest = max([latest, *(ns * 1e-9 for ns in column.to_pylist() if ns is not None)])
    return latest


def test_completed_run_verifies(spawn: Spawn, tmp_path: Path) -> None:
    path = tmp_path / "done.rrd"
    summary = spawn(*sim_args(tmp_path, None, 3.0, "--record", str(path)), name="done").summary()
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"])
    assert summary["recording"] == str(path)
    ok, message = verify_rrd(path)
    assert ok, message
    done = python_m("rerun", "rrd", "verify", str(path))
    assert done.returncode == 0, done.stdout + done.stderr
    assert last_trajectory_time_s(path) == pytest.approx(3.0, abs=0.02)
    printed = python_m("rerun", "rrd", "print", str(path))
    assert printed.returncode == 0 and "/xy/reference" in printed.stdout


@pytest.mark.timing  # the loss bound is wall-clock (flush interval vs the kill)
def test_sigkill_loses_under_a_second_and_is_repaired(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    path = tmp_path / "killed.rrd"
    sim = spawn(*sim_args(tmp_path, port, 30.0, "--record", str(path)), name="killed")
    with StateLog(port) as log:
        log.wait_for(lambda s: s["mode"] == "running" and s["t"] >= 3.0, 40.0)
        os.kill(sim.proc.pid, signal.SIGKILL)  # the daemon only: as if it crashed
        killed_s = time.monotonic()
        sim.wait(5.0)
        last = log.samples()[-1].state
    sim.signal_group(signal.SIGKILL)  # the world simulator it leaves behind
    # trajectory time at the kill: the last sample's t plus what ran since its stamp
    t_kill = last["t"] + (killed_s - last["stamp"])
    assert not has_footer(path) and not verify_rrd(path)[0]
    printed = python_m("rerun", "rrd", "print", str(path))
    assert printed.returncode == 0 and "/xy/actual" in printed.stdout, printed.stderr[-500:]

    on_start = tmp_path / "robot" / "runs" / "earlier.rrd"
    on_start.parent.mkdir(parents=True)
    shutil.copyfile(path, on_start)

    # one documented command repairs it
    done = python_m("qbotd.recording", "repair", str(path))
    assert done.returncode == 0 and "repaired" in done.stdout, done.stderr
    ok, message = verify_rrd(path)
    assert ok, message
    assert path.with_name("killed.rrd.truncated").is_file()
    recovered = last_trajectory_time_s(path)
    print(f"killed at t = {t_kill:.3f} s, recording holds up to t = {recovered:.3f} s")
    assert t_kill - 1.0 <= recovered <= t_kill + 0.05

    # and the daemon repairs what is left in its recording directory when it starts
    port = free_port()
    config = plant_config(tmp_path / "robot", port)
    daemon = spawn("run", "--config", str(config), name="restart")
    with client(port, timeout_s=3.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        deadline = time.monotonic() + 30.0
        while not has_footer(on_start) and time.monotonic() < deadline:
            time.sleep(0.2)
    ok, message = verify_rrd(on_start)
    assert ok, message
    assert on_start.with_name("earlier.rrd.truncated").is_file()
    assert last_trajectory_time_s(on_start) == pytest.approx(recovered, abs=1e-6)
    daemon.signal_group(signal.SIGTERM)
    assert daemon.wait(10.0) == 0
    assert "repaired the cut-short recording" in daemon.stderr()


def lateness_in(path: Path) -> dict[int, float]:
    """Each recorded tick's ``timing/lateness_s``, by tick sequence number."""
    out: dict[int, float] = {}
    for chunk in rerun.chunk.RrdReader(path).stream():
        if "tick" in chunk.timeline_names and str(chunk.entity_path) == "/timing/lateness_s":
            batch = chunk.to_record_batch()
            values = batch.column("Scalars:scalars").to_pylist()
            for seq, value in zip(batch.column("tick").to_pylist(), values, strict=True):
                out[seq] = value[0]
    return out


def test_lateness_is_one_figure_in_summary_recording_and_telemetry(
    spawn: Spawn, tmp_path: Path
) -> None:
    port = free_port()
    path = tmp_path / "late.rrd"
    with StateLog(port) as log:
        sim = spawn(*sim_args(tmp_path, port, 3.0, "--record", str(path)), name="late")
        summary = sim.summary()
        samples = log.samples()
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"])
    recorded = lateness_in(path)
    # every tick of the run, none missing (a loaded machine skips deadlines, not ticks:
    # 289 ticks for the 3 s run were seen at load 7)
    assert len(recorded) >= 200 and max(recorded) - min(recorded) + 1 == len(recorded)
    # The recording also holds the tick that ended the run (mode "finished"); the run's
    # figures are over its ticks in mode starting or running.
    table = run_table(path)
    modes = dict(zip(table.column("tick").to_pylist(), table.column("mode").to_pylist(), strict=True))
    values = np.array([v for seq, v in recorded.items() if modes[seq] in ("starting", "running")])
    assert len(values) == len(recorded) - 1
    # the summary's p99 is the nearest-rank p99 of the recording's per-tick lateness
    assert summary["lateness_p99_s"] == float(np.percentile(values, 99, method="inverted_cdf"))
    assert summary["lateness_p50_s"] == float(np.percentile(values, 50, method="inverted_cdf"))
    assert summary["lateness_p99_s"] in values  # a lateness some tick really had
    # and zenoh's state samples carry the same per-tick values
    published = {s.state["seq"]: s.state["lateness"] for s in samples}
    common = recorded.keys() & published.keys()
    assert len(common) >= 0.9 * len(recorded)
    assert all(published[seq] == recorded[seq] for seq in common)


# Recorded entity -> (state key, index) of the same per-tick value on zenoh.
_SAME_AS_STATE = {
    "/error/ex": ("error", 0), "/error/ey": ("error", 1), "/error/etheta": ("error", 2),
    "/u/v": ("u", 0), "/u/omega": ("u", 1),
    "/timing/lateness_s": ("lateness", None), "/timing/compute_s": ("compute", None),
    "/timing/pose_age_s": ("pose_age", None),
    **{f"/pose_measured#{i}": ("pose_measured", i) for i in range(3)},  # three values a row
    **{f"/gains/{name}": ("gains", i) for i, name in enumerate(
        ("k_v_x", "k_v_y", "k_v_theta", "k_omega_x", "k_omega_y", "k_omega_theta")
    )},
}  # fmt: skip


def recorded_series(path: Path) -> tuple[dict[str, dict[int, float]], dict[int, list[float]]]:
    """Every recorded per-tick scalar series by entity and tick, and the xy positions by tick."""
    series: dict[str, dict[int, float]] = {}
    xy: dict[int, list[float]] = {}
    for chunk in rerun.chunk.RrdReader(path).stream():
        if "tick" not in chunk.timeline_names:
            continue
        entity = str(chunk.entity_path)
        batch = chunk.to_record_batch()
        ticks = batch.column("tick").to_pylist()
        if entity == "/xy/actual":
            column = batch.column("Points2D:positions").to_pylist()
            for seq, value in zip(ticks, column, strict=True):
                xy[seq] = list(value[0])
        elif entity == "/pose_measured":
            column = batch.column("Scalars:scalars").to_pylist()
            for i in range(3):
                target = series.setdefault(f"{entity}#{i}", {})
                for seq, value in zip(ticks, column, strict=True):
                    target[seq] = value[i]
        elif entity in _SAME_AS_STATE:
            column = batch.column("Scalars:scalars").to_pylist()
            target = series.setdefault(entity, {})
            for seq, value in zip(ticks, column, strict=True):
                target[seq] = value[0]
    return series, xy


def test_every_recorded_series_equals_the_state_telemetry(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    path = tmp_path / "same.rrd"
    with StateLog(port) as log:
        sim = spawn(*sim_args(tmp_path, port, 3.0, "--record", str(path)), name="same")
        summary = sim.summary()
        samples = {s.state["seq"]: s.state for s in log.samples()}
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"])
    series, xy = recorded_series(path)
    assert set(series) == set(_SAME_AS_STATE)
    for entity, (key, index) in _SAME_AS_STATE.items():
        recorded = series[entity]
        common = recorded.keys() & samples.keys()
        assert len(recorded) >= 200 and len(common) >= 0.9 * len(recorded), entity
        for seq in common:
            value = samples[seq][key] if index is None else samples[seq][key][index]
            # bit for bit: both carry the float64 the tick computed (NaN: no pose yet)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                assert math.isnan(recorded[seq]), (entity, seq)
            else:
                assert recorded[seq] == value, (entity, seq)
    assert len(xy) >= 200
    for seq in xy.keys() & samples.keys():
        # Points2D are float32; the pose is the filter's float64 (no longer NatNet's float32)
        assert xy[seq] == [float(np.float32(v)) for v in samples[seq]["pose"][:2]]
