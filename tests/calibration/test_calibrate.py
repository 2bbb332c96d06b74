"""qbotd calibrate on recordings with known answers: the daemon against the in-process
plant (its forward-speed scale and actuation latency are exact), recorded to real .rrd
files by the daemon's own recording manager, read back and fitted; and every kind of file
it must refuse in one line."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from qbotd.calibration import CalibrationError, calibrate_run, read_recording
from qbotd.config import load_config, parse_config
from qbotd.recording import Recorder
from qbotd.runtime.records import TickRecord
from tests.calibration.support import record_run
from tests.recording.support import circle

KEYS = ("speed_scale", "omega_scale", "actuation_latency_s", "pose_latency_s")
THESIS_SCALE = 1.0 / 0.83  # the thesis's robot: 0.535 m for 0.5 m; its correction 0.83


def qbotd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "qbotd", *args], capture_output=True, text=True, timeout=120
    )


def recorded(tmp_path: Path, scale: float, latency_s: float, *, seed: int = 1,
             noise_m: float = 0.001, noise_rad: float = 0.0087, **run: object) -> Path:  # fmt: skip
    path = tmp_path / f"run-{scale:.3f}-{latency_s:.3f}-{seed}.rrd"
    config = parse_config({
        "plant": {"forward_speed_scale": scale, "actuation_latency_s": latency_s,
                  "pose_noise_m": noise_m, "seed": seed},
        "run": run,
    })  # fmt: skip
    daemon, _, _ = record_run(path, config, angle_noise_rad=noise_rad)
    assert path.is_file(), daemon.reason
    return path


@pytest.mark.parametrize(
    ("scale", "latency_s", "seed"),
    [(THESIS_SCALE, 0.05, 1), (THESIS_SCALE, 0.2, 2), (1.0, 0.1, 3), (0.83, 0.0, 4),
     (1.2, 0.1, 5)],
)  # fmt: skip
def test_known_answers(tmp_path: Path, scale: float, latency_s: float, seed: int) -> None:
    """1 mm and 0.5 degree of pose noise, the default 27 s circle from the thesis's start."""
    cal = calibrate_run(read_recording(recorded(tmp_path, scale, latency_s, seed=seed)))
    assert cal.speed_scale == pytest.approx(scale, rel=0.005)
    assert cal.omega_scale == pytest.approx(1.0, abs=0.01)
    # measured spread over seeds: 3 ms (sigma reported 3.3 to 4 ms)
    assert cal.actuation_latency_s == pytest.approx(latency_s, abs=0.012)
    for key in KEYS[:3]:
        truth = {"speed_scale": scale, "omega_scale": 1.0, "actuation_latency_s": latency_s}[key]
        sigma = getattr(cal, f"{key}_sigma")
        assert 0.0 < sigma < 0.02 and abs(getattr(cal, key) - truth) < 5.0 * sigma, key
    assert cal.pose_latency_s == 0.0  # the plant's poses are fresh
    raw = "pose_measured" in {f.name for f in dataclasses.fields(TickRecord)}  # issue 11 on
    assert cal.pose_series == ("pose_measured" if raw else "pose")


def test_the_thesis_robot_through_the_command_line(tmp_path: Path) -> None:
    """qbotd calibrate on a recording of the thesis's robot writes v_correction 0.83 and
    the latency, in a fragment every config loader takes as it is."""
    path = recorded(tmp_path, THESIS_SCALE, 0.05)
    out = tmp_path / "cal.toml"
    proc = qbotd("calibrate", str(path), "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    for key in KEYS:
        assert isinstance(result[key], float) and isinstance(result[f"{key}_sigma"], float)
    config = load_config(out)
    assert config.run.v_correction == pytest.approx(0.83, abs=0.004)
    assert config.run.v_correction == pytest.approx(1.0 / result["speed_scale"], rel=1e-5)
    assert config.run.omega_correction == pytest.approx(1.0 / result["omega_scale"], rel=1e-5)
    assert config.control.actuation_latency_s == pytest.approx(0.05, abs=0.012)
    assert set(tomllib.loads(out.read_text())) == {"run", "control"}
    table = qbotd("calibrate", str(path))
    assert table.returncode == 0 and "v_correction = 0.8" in table.stdout  # 0.829..0.831
    assert "speed_scale" in table.stdout and "actuation_latency_s" in table.stdout


def test_the_calibration_corrects_the_robot(tmp_path: Path) -> None:
    """The fragment on the robot it was measured on: the 0.5 m circle with a 1/0.83 robot
    grows to about 0.55 m uncorrected; corrected it holds within a millimetre."""
    path = recorded(tmp_path, THESIS_SCALE, 0.05)
    out = tmp_path / "cal.toml"
    assert qbotd("calibrate", str(path), "--out", str(out)).returncode == 0
    fragment = tomllib.loads(out.read_text())
    plant = {"forward_speed_scale": THESIS_SCALE, "actuation_latency_s": 0.05}
    errors = {}
    for name, data in (("raw", {"plant": plant}), ("calibrated", {**fragment, "plant": plant})):
        _, _, truth = record_run(None, parse_config(data))
        radius = np.hypot([p.x_m for p in truth], [p.y_m for p in truth])[900:]  # after 9 s
        errors[name] = float(np.sqrt(np.mean((radius - 0.5) ** 2)))
    assert errors["raw"] > 0.04 and errors["calibrated"] < 0.002, errors


def still_recording(path: Path, seconds: float, v_mps: float = 0.0) -> Path:
    """A recording of ticks that command ``v_mps`` while the pose stays put."""
    with Recorder(path) as recorder:
        recorder.start(circle())
        for seq in range(int(seconds * 100)):
            t = seq * 0.01
            recorder.record_tick(TickRecord(
                seq=seq, t_s=t, stamp_s=100.0 + t, pose=(0.4, 0.0, 1.5), nominal=(0.4, 0.0, 1.5),
                error=(0.0, 0.0, 0.0), u=(v_mps, 0.0), mode="running", gains=(0.0,) * 6,
                pose_age_s=0.005, lateness_s=0.0, compute_s=0.0,
            ))  # fmt: skip
    return path


def test_unusable_recordings_are_refused_in_one_line(tmp_path: Path) -> None:
    good = recorded(tmp_path, 1.0, 0.0, noise_m=0.0, noise_rad=0.0)
    truncated = tmp_path / "truncated.rrd"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    text = tmp_path / "notes.rrd"
    text.write_text("not a recording\n" * 100)
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    other = tmp_path / "other.rrd"
    with Recorder(other) as rec:  # a Rerun recording, but of ticks that never ran
        rec.start(circle())
    short = recorded(tmp_path, 1.0, 0.0, seed=7, max_duration_s=2.0)
    cases = {
        tmp_path / "missing.rrd": "no such recording",
        truncated: "cut short or damaged",
        text: "not a Rerun recording",
        empty: "not a Rerun recording",
        other: "holds no ticks",
        short: "the run lasted 2.00 s; at least 3 s",  # the recording keeps the last tick
        still_recording(tmp_path / "still.rrd", 5.0, 0.3): "the robot moved 0.00 m",
    }
    for path, message in cases.items():
        proc = qbotd("calibrate", str(path), "--out", str(tmp_path / "never.toml"))
        assert proc.returncode == 2, (path, proc.stdout, proc.stderr)
        assert message in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert proc.stderr.startswith(f"qbotd calibrate: {path}: "), proc.stderr
    assert not (tmp_path / "never.toml").exists()


def test_a_foreign_rerun_file_is_not_a_qbotd_recording(tmp_path: Path) -> None:
    import rerun as rr

    path = tmp_path / "foreign.rrd"
    stream = rr.RecordingStream("someone-else")
    stream.save(path)
    stream.set_time("tick", sequence=1)
    stream.log("points", rr.Points2D([[0.0, 0.0]]))
    stream.flush()
    stream.disconnect()
    with pytest.raises(CalibrationError, match="not a qbotd recording"):
        read_recording(path)


def test_a_run_that_does_not_turn_cannot_calibrate_the_turn_rate(tmp_path: Path) -> None:
    with Recorder(tmp_path / "straight.rrd") as recorder:
        recorder.start(circle())
        for seq in range(500):  # 5 s straight along x at 0.2 m/s
            t = seq * 0.01
            recorder.record_tick(TickRecord(
                seq=seq, t_s=t, stamp_s=t, pose=(0.2 * t, 0.0, 0.0), nominal=(0.0, 0.0, 0.0),
                error=(0.0, 0.0, 0.0), u=(0.2, 0.0), mode="running", gains=(0.0,) * 6,
                pose_age_s=0.0, lateness_s=0.0, compute_s=0.0,
            ))  # fmt: skip
    run = read_recording(tmp_path / "straight.rrd")
    with pytest.raises(CalibrationError, match="turned 0.00 rad"):
        calibrate_run(run)
    assert math.isclose(float(np.nanmax(run.pose[:, 0])), 0.998, abs_tol=1e-3)


def unicycle_recording(path: Path, scale: float, latency_s: float, age_s: float) -> None:
    """A recording written with qbotd's own column writer, of a unicycle driven by varying
    commands with a known speed scale and latency, poses ``age_s`` old at their ticks: the
    raw poses in ``pose_measured`` (as the daemon records them from issue 11 on), and a
    ``pose`` that is wrong (a filtered estimate 0.3 s behind) so only the raw one fits."""
    import rerun as rr

    from qbotd.recording.blueprint import TIMELINE
    from qbotd.recording.columns import send_ticks

    dt, n, sub = 0.01, 1200, 20
    t = np.arange(n) * dt
    u = np.column_stack((0.25 + 0.1 * np.sin(0.9 * t), 0.8 * np.sin(0.5 * t) + 0.3))
    fine = np.arange(0, n * sub) * (dt / sub)  # integrate on a fine grid
    idx = np.clip(np.floor((fine - latency_s) / dt).astype(int), -1, n - 1)
    held = np.where(idx[:, None] >= 0, u[np.maximum(idx, 0)], 0.0)
    theta = np.concatenate(([0.0], np.cumsum(held[:-1, 1]) * dt / sub))
    v = scale * held[:, 0]
    x = np.concatenate(([0.0], np.cumsum(v[:-1] * np.cos(theta[:-1])) * dt / sub))
    y = np.concatenate(([0.0], np.cumsum(v[:-1] * np.sin(theta[:-1])) * dt / sub))
    def at(lag_s: float) -> np.ndarray:
        return np.column_stack([np.interp(t - lag_s, fine, c) for c in (x, y, theta)])

    measured, wrong = at(age_s), at(age_s + 0.3)
    raw = "pose_measured" in {f.name for f in dataclasses.fields(TickRecord)}  # issue 11 on
    ticks = [TickRecord(seq=i, t_s=float(t[i]), stamp_s=float(t[i]), pose=tuple(wrong[i]),
                        nominal=(0.0, 0.0, 0.0), error=(0.0, 0.0, 0.0), u=tuple(u[i]),
                        mode="running", gains=(0.0,) * 6, pose_age_s=age_s, lateness_s=0.0,
                        compute_s=0.0) for i in range(n)]  # fmt: skip
    if raw:
        ticks = [dataclasses.replace(tick, pose_measured=tuple(measured[i]))
                 for i, tick in enumerate(ticks)]  # fmt: skip
    stream = rr.RecordingStream("qbotd")
    stream.save(path)
    stream.log("xy/reference", rr.LineStrips2D([circle()]), static=True)
    send_ticks(stream, ticks)
    if not raw:  # written as the daemon writes it from issue 11 on
        index = [rr.TimeColumn(TIMELINE, duration=t), rr.TimeColumn("tick", sequence=np.arange(n))]
        stream.send_columns("pose_measured", indexes=index,
                            columns=rr.Scalars.columns(scalars=measured))  # fmt: skip
    stream.flush()
    stream.disconnect()


def test_the_raw_pose_measured_is_preferred_and_pose_ages_count(tmp_path: Path) -> None:
    path = tmp_path / "unicycle.rrd"
    unicycle_recording(path, 1.2, 0.08, 0.015)
    run = read_recording(path)
    assert run.source == "pose_measured"
    cal = calibrate_run(run)
    assert cal.speed_scale == pytest.approx(1.2, rel=1e-3)
    assert cal.omega_scale == pytest.approx(1.0, rel=1e-3)
    assert cal.actuation_latency_s == pytest.approx(0.08, abs=0.002)
    assert cal.pose_latency_s == pytest.approx(0.015) and cal.pose_latency_s_sigma < 1e-9


def test_help_and_the_latency_search_bound(tmp_path: Path) -> None:
    assert "usage: qbotd calibrate" in qbotd("calibrate", "--help").stdout
    path = tmp_path / "unicycle.rrd"
    unicycle_recording(path, 1.0, 0.3, 0.0)
    found = {m: json.loads(qbotd("calibrate", str(path), "--json", "--max-latency", m).stdout)
             for m in ("0.5", "0.2")}  # fmt: skip
    assert found["0.5"]["actuation_latency_s"] == pytest.approx(0.3, abs=0.002)
    assert found["0.2"]["actuation_latency_s"] <= 0.2 + 1e-9  # searched up to 0.2 s only
    bad = qbotd("calibrate", str(path), "--max-latency", "2")
    assert bad.returncode == 2 and "must be in [0.05, 0.9] s" in bad.stderr


def test_a_fragment_for_one_table(tmp_path: Path) -> None:
    from qbotd.config.corrections import correction_for
    from qbotd.control.table_source import open_table

    path = tmp_path / "unicycle.rrd"
    unicycle_recording(path, 1.2, 0.05, 0.0)
    out = tmp_path / "t9.toml"
    done = qbotd("calibrate", str(path), "--table", "circle_r0.5_T9", "--out", str(out))
    assert done.returncode == 0, done.stderr
    config = load_config(out)
    assert set(tomllib.loads(out.read_text())) == {"corrections", "control"}
    for name, expected in (("circle_r0.5_T9", 1 / 1.2), ("circle_r0.5_T18", 1.0)):
        v, _, _ = correction_for(config.corrections, config.run, open_table(f"builtin:{name}"),
                                 f"builtin:{name}")  # fmt: skip
        assert v == pytest.approx(expected, rel=1e-3), name
    bad = qbotd("calibrate", str(path), "--table", "", "--out", str(out))
    assert bad.returncode == 2 and "cannot be written as a config" in bad.stderr
