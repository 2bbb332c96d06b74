"""``qbotd compare`` on real ``qbotd sim`` recordings, through the real processes.

A run on the perfect world simulator against its re-simulation (settle times within
0.2 s); a robot driving 1.2 times the command, which the ideal model misses and the
calibrated model (``qbotd calibrate --out``, then ``--config``) reproduces.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import pytest

from qbotd.cli.main import make_parser
from tests.system.conftest import QbotdProcess, python_m, sim_args

pytestmark = [pytest.mark.system]

DURATION_S = 9.0  # one lap of builtin:circle_r0.5_T9, the default table: settled by 4 s
SETTLE_TOLERANCE_S = 0.2
ATTEMPTS = 3


def sim_run(directory: Path, name: str, *extra: str) -> tuple[Path, dict[str, Any]]:
    """A recorded ``qbotd sim`` run: (its recording, its --json summary)."""
    rrd = directory / f"{name}.rrd"
    proc = QbotdProcess(sim_args(directory, None, DURATION_S, "--record", str(rrd), *extra),
                        cwd=directory, name=name)  # fmt: skip
    try:
        summary = proc.summary()
    finally:
        proc.close()
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"])
    return rrd, summary


@pytest.fixture(scope="module")
def perfect(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    return sim_run(tmp_path_factory.mktemp("perfect"), "perfect")


@pytest.fixture(scope="module")
def fast(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    return sim_run(tmp_path_factory.mktemp("fast"), "fast", "--speed-scale", "1.2")


def compare(rrd: Path, *args: str) -> dict[str, Any]:
    done = python_m("qbotd", "compare", str(rrd), "--json", *args, cwd=rrd.parent)
    assert done.returncode == 0, done.stderr
    result: dict[str, Any] = json.loads(done.stdout)
    assert set(result) == {"experiment", "simulation"}
    return result


def test_the_experiment_is_the_runs_own_summary(perfect: tuple[Path, dict[str, Any]]) -> None:
    rrd, run = perfect
    experiment = compare(rrd)["experiment"]
    for key in ("max_position_error_m", "path_length_m", "rms_position_error_m",
                "lateness_p50_s", "lateness_p99_s", "lateness_max_s"):  # fmt: skip
        assert experiment[key] == pytest.approx(run[key], abs=1e-12), key
    for key in ("settle_time_s", "duration_s"):  # the timeline holds whole nanoseconds
        assert experiment[key] == pytest.approx(run[key], abs=1e-9), key
    assert experiment["final_error"] == pytest.approx(run["final_error"], abs=1e-12)


@pytest.mark.timing  # a stall of the shared machine holds the measured pose back for 100 ms
def test_settle_times_agree_on_a_perfect_robot(perfect: tuple[Path, dict[str, Any]],
                                               tmp_path: Path) -> None:  # fmt: skip
    # Measured with issue 11's filter and prediction, 4 runs at load 1.2 to 1.8: experiment
    # 3.550, 3.550, 3.571, 3.560 s beside 3.60 s simulated (0.03 to 0.05 s apart). Before
    # them, at load 2 to 4, a stall that held the mocap pose back for up to 0.12 s put the
    # measured error over 1 cm late in the run and the experiment's settle at 4.4 to 8.9 s
    # in 4 runs of 5 (the mean errors of both stayed within 1 mm of each other). Up to 3
    # runs, one within 0.2 s passes: to be run apart from the bulk, as timing is.
    seen = []
    rrd = perfect[0]
    for attempt in range(ATTEMPTS):
        if attempt:
            rrd, _ = sim_run(tmp_path, f"again{attempt}")
        result = compare(rrd)
        exp, sim = result["experiment"]["settle_time_s"], result["simulation"]["settle_time_s"]
        seen.append((exp, sim))
        if exp is not None and sim is not None and abs(exp - sim) <= SETTLE_TOLERANCE_S:
            break
    else:
        pytest.fail(f"settle times (experiment, simulation) of {ATTEMPTS} runs: {seen}")
    print(f"settle times (experiment, simulation): {seen}")


def final_m(summary: dict[str, Any]) -> float:
    return math.hypot(*summary["final_error"][:2])


def test_the_ideal_model_misses_a_fast_robot_and_the_calibration_closes_it(
    fast: tuple[Path, dict[str, Any]]
) -> None:
    rrd, _ = fast
    ideal = compare(rrd)
    exp, sim = ideal["experiment"], ideal["simulation"]
    # 1.2x the speed on the same clock: the robot runs ahead of the reference, a wider path
    assert sim["path_length_m"] < 0.95 * exp["path_length_m"], (sim, exp)
    assert final_m(exp) - final_m(sim) > 0.02, (sim, exp)
    cal = rrd.with_name("cal.toml")
    done = python_m("qbotd", "calibrate", str(rrd), "--out", str(cal), cwd=rrd.parent)
    assert done.returncode == 0, done.stderr
    closed = compare(rrd, "--config", str(cal), "--out", str(rrd.with_name("cmp.rrd")))
    exp, sim = closed["experiment"], closed["simulation"]
    # Measured, five runs (three beside three CPU hogs): simulated over experiment's path
    # 0.915-0.917 ideal, 0.995-0.998 calibrated; final errors 51 mm apart ideal, 0.01-0.7 mm
    # calibrated. The largest error (about 110 mm, at the start, 0.1 m off the reference)
    # was 6.5-7.7 mm apart ideal, 0.7-2.2 mm calibrated, and 5.7 mm once on a loaded CI
    # machine whose stall held the start's pose back: too close to tell the models apart.
    assert sim["path_length_m"] == pytest.approx(exp["path_length_m"], rel=0.01)
    assert abs(final_m(sim) - final_m(exp)) < 0.005, (sim, exp)


def test_the_comparison_recording_has_both_paths_their_difference_and_a_layout(
    perfect: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    import rerun.chunk

    out = tmp_path / "cmp.rrd"
    compare(perfect[0], "--out", str(out))
    entities = {str(c.entity_path) for c in rerun.chunk.RrdReader(out).stream()}
    want = {"/xy/reference", "/xy/experiment", "/xy/simulation", "/difference/distance_m",
            "/difference/theta_rad", "/error/experiment/ex", "/error/simulation/ex", "/summary"}
    assert want <= entities, want - entities
    assert rerun.chunk.RrdReader(out).blueprints(), "the layout must be in the file"


def test_bad_inputs_are_one_line_errors(perfect: tuple[Path, dict[str, Any]],
                                        tmp_path: Path) -> None:  # fmt: skip
    for args, needle in (
        (["missing.rrd"], "no such recording"),
        ([str(perfect[0]), "--out", "cmp.txt"], "name it .rrd"),
        ([str(perfect[0]), "--config", "none.toml"], "no such configuration file"),
    ):
        done = python_m("qbotd", "compare", *args, cwd=tmp_path)
        assert done.returncode == 2, (args, done.stderr)
        lines = [ln for ln in done.stderr.splitlines() if ln.startswith("qbotd compare: ")
                 and "reading" not in ln]  # fmt: skip
        assert len(lines) == 1 and needle in lines[0] and "Traceback" not in done.stderr


@pytest.mark.parametrize("command", ["export", "compare"])
def test_help_ends_with_an_example(command: str) -> None:
    parser = make_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert isinstance(sub, argparse._SubParsersAction)
    text = sub.choices[command].format_help()
    tail = text.strip().splitlines()
    assert "example:" in tail[-6:][0] or any(ln.startswith("example:") for ln in tail[-8:])
    assert tail[-1].strip().startswith(("qbotd", "rerun", "python"))
