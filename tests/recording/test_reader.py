"""The general recording reader and the export's table, on real .rrd files: the recorder's own,
one with a series the reader has never heard of, one from before the exact values, foreign ones."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from qbotd.analysis.export import run_table
from qbotd.config import Config
from qbotd.recording import Recorder
from qbotd.recording.bench import _old_send_ticks, bench_ticks
from qbotd.recording.columns import log_event, log_static, send_ticks
from qbotd.recording.reader import ReadError, read_tables
from qbotd.recording.runmeta import run_metadata
from qbotd.runtime.records import Event, TickRecord
from tests.recording.support import circle

# one lap of the 9 s circle: the heading runs from pi/2 past pi to 5 pi / 2
TICKS = bench_ticks(900)


def recorded(path: Path, ticks: list[TickRecord], *, metadata: bool = True) -> Path:
    recorder = Recorder(path)
    meta = run_metadata(Config(), "builtin:circle_r0.5_T9") if metadata else None
    recorder.start(circle(), threaded=False, metadata=meta)
    starting = Event("starting", 1000.0, "run 1 on builtin:circle_r0.5_T9")
    finished = Event("finished", 1009.0, "completed 9.00 s of the trajectory", 9.0)
    recorder.write([starting, *ticks, finished])
    recorder.close()
    return path


def test_the_recorders_file_reads_back_every_field_exactly(tmp_path: Path) -> None:
    table = run_table(recorded(tmp_path / "run.rrd", TICKS))
    assert table.num_rows == len(TICKS)
    rows = table.to_pylist()
    for row, rec in zip(rows, TICKS, strict=True):
        assert row["tick"] == rec.seq
        assert row["t_s"] == pytest.approx(rec.t_s, abs=1e-9)  # whole nanoseconds
        assert (row["pose_x_m"], row["pose_y_m"], row["pose_theta_rad"]) == rec.pose
        assert (row["error_x_m"], row["error_y_m"], row["error_theta_rad"]) == rec.error
        for got, want in zip((row["nominal_x_m"], row["nominal_y_m"], row["nominal_theta_rad"]),
                             rec.nominal, strict=True):  # fmt: skip
            assert got == pytest.approx(want, abs=1e-12)
        assert (row["u_v_mps"], row["u_omega_radps"]) == rec.u and row["mode"] == rec.mode
        gains = tuple(row[f"k_{i}{j}"] for i in (1, 2) for j in (1, 2, 3))
        assert gains == rec.gains
        assert (row["pose_age_s"], row["lateness_s"], row["compute_s"]) == (
            rec.pose_age_s, rec.lateness_s, rec.compute_s)  # fmt: skip
    assert rows[-1]["pose_theta_rad"] > 2 * math.pi  # the heading's turns are kept
    tables = read_tables(tmp_path / "run.rrd")
    assert tables.meta is not None and tables.meta["table"] == "builtin:circle_r0.5_T9"
    assert tables.meta["config"]["run"]["v_correction"] == 1.0
    assert "telemetry" not in tables.meta["config"]  # the machine's sections stay out
    assert tables.events.column("kind").to_pylist() == ["starting", "finished"]
    assert tables.events.column("t_s").to_pylist() == [0.0, 9.0]


def raw_recording(path: Path, ticks: list[TickRecord], *, state: bool, extra: bool) -> Path:
    """A recording written with the recorder's own column functions (``state``), or as
    3be07c8 wrote it (before the exact values), optionally with a series no reader knows."""
    stream = rr.RecordingStream("qbotd")
    stream.save(path)
    log_static(stream, circle())
    (send_ticks if state else _old_send_ticks)(stream, ticks)
    if extra:
        seq = np.array([r.seq for r in ticks], dtype=np.int64)
        indexes = [rr.TimeColumn("trajectory_time", duration=[r.t_s for r in ticks]),
                   rr.TimeColumn("tick", sequence=seq)]  # fmt: skip
        stream.send_columns("wheels/left_mps", indexes=indexes,
                            columns=rr.Scalars.columns(scalars=seq * 0.5))  # fmt: skip
        stream.log("battery", rr.SeriesLines(names=["volts", "amps"]), static=True)
        stream.send_columns("battery", indexes=indexes,
                            columns=rr.Scalars.columns(scalars=np.column_stack((seq, -seq))))  # fmt: skip
    log_event(stream, Event("finished", 0.0, "done", ticks[-1].t_s))
    stream.flush(timeout_sec=5.0)
    stream.disconnect()
    return path


def test_a_series_the_reader_does_not_know_becomes_columns(tmp_path: Path) -> None:
    table = run_table(raw_recording(tmp_path / "x.rrd", TICKS[:200], state=True, extra=True))
    assert table.column("wheels_left_mps").to_pylist() == [r.seq * 0.5 for r in TICKS[:200]]
    assert table.column("battery_volts").to_pylist() == [float(r.seq) for r in TICKS[:200]]
    assert table.column("battery_amps").to_pylist() == [-float(r.seq) for r in TICKS[:200]]


def test_recordings_before_the_exact_values_export_the_plotted_pose(tmp_path: Path) -> None:
    table = run_table(raw_recording(tmp_path / "old.rrd", TICKS, state=False, extra=False))
    assert "mode" not in table.column_names
    assert table.num_rows == len(TICKS)
    for i, axis in enumerate(("x_m", "y_m", "theta_rad")):
        got = np.asarray(table.column(f"pose_{axis}").to_numpy(zero_copy_only=False))
        want = np.array([r.pose[i] for r in TICKS])
        assert np.abs(got - want).max() < 1e-6, axis  # float32 in the file, turns unwrapped


def test_foreign_and_empty_recordings_are_one_line_errors(tmp_path: Path) -> None:
    foreign = tmp_path / "foreign.rrd"
    stream = rr.RecordingStream("someone-else")
    stream.save(foreign)
    stream.log("points", rr.Points2D([[0.0, 1.0]]))
    stream.flush(timeout_sec=5.0)
    stream.disconnect()
    with pytest.raises(ReadError, match="not a qbotd recording"):
        read_tables(foreign)
    empty_run = tmp_path / "no-ticks.rrd"
    recorder = Recorder(empty_run)
    recorder.start(circle(), threaded=False)
    recorder.close()
    with pytest.raises(ReadError, match="holds no ticks"):
        read_tables(empty_run)
    with pytest.raises(ReadError, match="no such recording"):
        read_tables(tmp_path / "missing.rrd")
