"""``qbotd export`` of a real ``qbotd sim`` recording against the state telemetry of the same run.

The run publishes every tick on ``qbot/<id>/state`` (a real zenoh session, peer mode on
127.0.0.1) and records it; the export must hold one row per recorded tick with every
field, equal to what telemetry published, in Parquet (read by pyarrow and DuckDB) and CSV
(read by the csv module).
"""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from tests.system.conftest import QbotdProcess, StateLog, free_port, python_m, sim_args

pytestmark = [pytest.mark.system]

DURATION_S = 3.0
AXES = ("x_m", "y_m", "theta_rad")
GAINS = [f"k_{i}{j}" for i in (1, 2) for j in (1, 2, 3)]
COLUMNS = [
    "t_s", "tick", *(f"pose_{a}" for a in AXES), *(f"nominal_{a}" for a in AXES),
    *(f"error_{a}" for a in AXES), "u_v_mps", "u_omega_radps", "mode", *GAINS,
    "pose_age_s", "lateness_s", "compute_s",
]  # fmt: skip


def same(a: Any, b: Any, tol: float = 0.0) -> bool:
    """Equal, NaN and None being the same absent value."""
    if isinstance(a, str | int) and not isinstance(a, bool) and not isinstance(a, float):
        return bool(a == b)
    absent_a = a is None or (isinstance(a, float) and math.isnan(a))
    absent_b = b is None or (isinstance(b, float) and math.isnan(b))
    if absent_a or absent_b:
        return absent_a and absent_b
    assert a is not None and b is not None
    return bool(abs(a - b) <= tol)


def expected(state: dict[str, Any]) -> dict[str, Any]:
    """The export's row for a state sample (SCHEMA.md's field names to the export's)."""
    row: dict[str, Any] = {"t_s": state["t"], "tick": state["seq"],
                           "mode": state["mode"], "pose_age_s": state["pose_age"],
                           "lateness_s": state["lateness"], "compute_s": state["compute"],
                           "u_v_mps": state["u"][0], "u_omega_radps": state["u"][1]}  # fmt: skip
    for key in ("pose", "nominal", "error"):
        row.update({f"{key}_{a}": v for a, v in zip(AXES, state[key], strict=True)})
    row.update(dict(zip(GAINS, state["gains"], strict=True)))
    if "pose_measured" in state:  # since issue 11's filter: the raw mocap pose beside it
        raw = state["pose_measured"] or [None] * 3
        row.update({f"pose_measured_{a}": v for a, v in zip(AXES, raw, strict=True)})
    return row


# t_s: the recording's timeline holds whole nanoseconds; nominal: pose - error, rounded once
TOLERANCE = {"t_s": 1e-9, **{f"nominal_{a}": 1e-12 for a in AXES}}


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[int, dict[str, Any]]]:
    """One 3 s ``qbotd sim`` run, recorded and watched over zenoh: (recording, states by seq)."""
    tmp = tmp_path_factory.mktemp("export")
    port = free_port()
    rrd = tmp / "run.rrd"
    with StateLog(port) as log:
        proc = QbotdProcess(sim_args(tmp, port, DURATION_S, "--record", str(rrd)), cwd=tmp,
                            name="sim")  # fmt: skip
        try:
            summary = proc.summary()
        finally:
            proc.close()
        samples = log.samples()
    assert summary["mode"] == "finished", summary["reason"]
    assert rrd.is_file() and log.bad == 0
    return rrd, {r.state["seq"]: r.state for r in samples}


def export(*args: str, cwd: Path) -> Any:
    return python_m("qbotd", "export", *args, cwd=cwd)


def test_parquet_equals_the_state_telemetry(run: tuple[Path, dict[int, dict[str, Any]]],
                                            tmp_path: Path) -> None:  # fmt: skip
    rrd, states = run
    done = export(str(rrd), "--to", "run.parquet", "--events", "events.parquet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = pq.read_table(tmp_path / "run.parquet")
    assert table.column_names[: len(COLUMNS)] == COLUMNS
    rows = table.to_pylist()
    ticks = [r["tick"] for r in rows]
    # as many rows as ticks: every tick of the run, from its start to the tick that ended it
    assert ticks == list(range(ticks[0], ticks[-1] + 1))
    assert rows[0]["mode"] == "starting" and rows[-1]["mode"] == "finished"
    assert rows[-1]["t_s"] == pytest.approx(DURATION_S, abs=1e-9)
    seen = [r for r in rows if r["tick"] in states]
    # zenoh on loopback delivers every sample (3 runs here: none lost); allow 2 %
    assert len(seen) >= 0.98 * len(rows), (len(seen), len(rows))
    for row in seen:
        want = expected(states[row["tick"]])
        for key, value in want.items():
            assert same(row[key], value, TOLERANCE.get(key, 0.0)), (row["tick"], key, row[key],
                                                                  value)  # fmt: skip
    events = pq.read_table(tmp_path / "events.parquet").to_pylist()
    assert [e["kind"] for e in events] == ["starting", "running", "finished"]
    assert events[-1]["t_s"] == pytest.approx(DURATION_S, abs=1e-9)


def test_parquet_reads_in_duckdb_and_csv_in_the_standard_library(
    run: tuple[Path, dict[int, dict[str, Any]]], tmp_path: Path
) -> None:
    import duckdb

    rrd, _ = run
    for name in ("run.parquet", "run.csv", "events.csv"):
        target = ["--to", name] if name.startswith("run") else ["--to", "x.csv", "--events", name]
        done = export(str(rrd), *target, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    reference = pq.read_table(tmp_path / "run.parquet").to_pylist()
    con = duckdb.connect()
    row = con.execute(
        "SELECT count(*), last(pose_x_m ORDER BY tick), count(DISTINCT mode) FROM "
        f"read_parquet('{tmp_path / 'run.parquet'}')"
    ).fetchone()
    assert row is not None
    count, last_x, modes = row
    assert count == len(reference) and last_x == reference[-1]["pose_x_m"] and modes == 3
    with open(tmp_path / "run.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(reference) and list(rows[0])[: len(COLUMNS)] == COLUMNS
    for got, want in zip(rows, reference, strict=True):
        for key in COLUMNS:
            value = want[key]
            if isinstance(value, str):
                assert got[key] == value
            elif value is None or (isinstance(value, float) and math.isnan(value)):
                assert got[key] == ""
            else:
                assert float(got[key]) == value, (key, got[key], value)  # exact: repr round-trips
    with open(tmp_path / "events.csv", newline="") as f:
        events = list(csv.DictReader(f))
    assert [e["kind"] for e in events] == ["starting", "running", "finished"]


def one_line_error(done: Any, *needles: str) -> None:
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_unreadable_recordings_and_outputs_are_one_line_errors(
    run: tuple[Path, dict[int, dict[str, Any]]], tmp_path: Path
) -> None:
    rrd, _ = run
    one_line_error(export("missing.rrd", "--to", "a.csv", cwd=tmp_path), "no such recording")
    (tmp_path / "empty.rrd").write_bytes(b"")
    one_line_error(export("empty.rrd", "--to", "a.csv", cwd=tmp_path), "empty")
    (tmp_path / "text.rrd").write_text("not a recording at all\n" * 10)
    one_line_error(export("text.rrd", "--to", "a.csv", cwd=tmp_path), "not a Rerun recording")
    cut = tmp_path / "cut.rrd"
    data = rrd.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    one_line_error(export(str(cut), "--to", "a.csv", cwd=tmp_path), "cut short",
                   "python -m qbotd.recording repair")  # fmt: skip
    one_line_error(export(str(rrd), "--to", "a.xlsx", cwd=tmp_path), ".parquet or .csv")
    one_line_error(export(str(rrd), "--to", "a.csv", "--events", "e.txt", cwd=tmp_path),
                   ".parquet or .csv")  # fmt: skip
    one_line_error(export(str(rrd), "--to", "no/such/dir/a.csv", cwd=tmp_path), "cannot write")
    assert not (tmp_path / "a.csv").exists()
    # the repair the message names makes it readable: the ticks that reached the file
    shutil.copy(cut, tmp_path / "cut2.rrd")
    repaired = python_m("qbotd.recording", "repair", "cut2.rrd", cwd=tmp_path)
    assert repaired.returncode == 0, repaired.stderr
    done = export("cut2.rrd", "--to", "a.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
