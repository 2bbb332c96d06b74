"""Every trajectory kind through a real ``qbotd sim`` process, recording on.

Tables are built by ``python -m gains build`` with a 40 s horizon while the runs last 3 s:
the recorder samples the whole reference at the start of a run while the loop queries it,
which is what crashed figure-eight and waypoint runs (``fp and xp are not of the same
length``, issue 9) before the reference's heading grid became immutable.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gains import load_table
from qbotd.recording import verify_rrd
from tests.system.conftest import Spawn, python_m, sim_args

pytestmark = pytest.mark.system

HORIZON_S = 40.0
RUN_S = 3.0
WAYPOINTS_CSV = "t_s,x_m,y_m\n0,0,0\n10,1,0.3\n20,1.5,1\n30,1,1.6\n40,0,2\n"
BUILD_FLAGS = {
    "circle": ["--radius", "0.5", "--period", "9"],
    "figure8": ["--half-width", "0.6", "--period", "20"],
    "line": ["--speed", "0.2", "--heading", "0.3"],
    "waypoints": ["--waypoints", "waypoints.csv"],
}


@pytest.fixture(scope="module")
def tables(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One table per kind, built by the gains CLI in a temporary directory."""
    directory = tmp_path_factory.mktemp("tables")
    (directory / "waypoints.csv").write_text(WAYPOINTS_CSV)
    built: dict[str, Path] = {}
    for kind, flags in BUILD_FLAGS.items():
        out = directory / f"{kind}.npz"
        done = python_m(
            "gains", "build", "--trajectory", kind, *flags, "--duration", f"{HORIZON_S:g}",
            "--dt", "0.01", "--out", str(out), cwd=directory, timeout_s=120.0,
        )  # fmt: skip
        assert done.returncode == 0, done.stdout + done.stderr
        built[kind] = out
    return built


@pytest.mark.parametrize("kind", list(BUILD_FLAGS))
def test_every_kind_runs_and_records(
    spawn: Spawn, tmp_path: Path, tables: dict[str, Path], kind: str
) -> None:
    x_nom, _ = load_table(tables[kind]).nominal_at(0.0)
    x0 = f"--x0={x_nom[0] + 0.02},{x_nom[1] - 0.01},{x_nom[2] + 0.02}"
    rrd = tmp_path / f"{kind}.rrd"
    args = sim_args(tmp_path, None, RUN_S, "--table", str(tables[kind]), x0, "--record", str(rrd))
    sim = spawn(*args, name=kind)
    summary = sim.summary()
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"], sim.stderr())
    assert "Traceback" not in sim.stderr(), sim.stderr()
    assert summary["recording"] == str(rrd)
    ok, message = verify_rrd(rrd)
    assert ok, message
    assert summary["max_position_error_m"] < 0.1
