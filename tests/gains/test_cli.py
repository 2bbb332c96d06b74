"""The gains command line: the default build, and bad input exiting 2 with nothing written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gains import load_table


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gains", *args], capture_output=True, text=True, timeout=120)


def test_build_default_case(tmp_path: Path) -> None:
    out = tmp_path / "t.npz"
    proc = run("build", "--trajectory", "circle", "--radius", "0.5", "--period", "9", "--duration", "27", "--dt", "0.01", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["samples"] == 2701 and summary["reference"]["radius_m"] == 0.5
    assert load_table(out).duration == 27.0


def test_build_other_shapes_and_weights(tmp_path: Path) -> None:
    wp = tmp_path / "wp.csv"
    wp.write_text("t_s,x_m,y_m\n0,0,0\n5,1,0.3\n10,2,1\n")
    weights = tmp_path / "w.toml"
    weights.write_text("Q = [[10, 0, 0], [0, 10, 0], [0, 0, 1]]\n")
    cases = [
        ["--trajectory", "figure8", "--half-width", "1", "--period", "30", "--duration", "30", "--dt", "0.05"],
        ["--trajectory", "line", "--speed", "0.2", "--heading", "0.5", "--duration", "5", "--dt", "0.01", "--q", "2,2,1", "--r", "1,0.5"],
        ["--trajectory", "waypoints", "--waypoints", str(wp), "--duration", "10", "--dt", "0.01", "--weights", str(weights)],
    ]
    for i, case in enumerate(cases):
        out = tmp_path / f"t{i}.npz"
        proc = run("build", *case, "--out", str(out))
        assert proc.returncode == 0, proc.stderr
        assert out.exists()
    assert load_table(tmp_path / "t2.npz").weights.q[0, 0] == 10.0


BASE = ["--duration", "27", "--dt", "0.01"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--trajectory", "circle", "--radius", "-0.5", "--period", "9", *BASE], "--radius: must be > 0"),
        (["--trajectory", "circle", "--radius", "0.5", "--period", "0", *BASE], "--period: must be > 0"),
        (["--trajectory", "circle", "--radius", "nan", "--period", "9", *BASE], "must be finite"),
        (["--trajectory", "circle", "--radius", "0.5", "--period", "9", "--duration", "1", "--dt", "2"], "larger than --duration"),
        (["--trajectory", "circle", "--radius", "0.5", "--period", "9", "--duration", "1.005", "--dt", "0.01"], "whole number"),
        (["--trajectory", "spiral", "--radius", "0.5", "--period", "9", *BASE], "invalid choice: 'spiral'"),
        (["--trajectory", "waypoints", "--waypoints", "/nonexistent/wp.csv", *BASE], "cannot read waypoint file"),
        (["--trajectory", "circle", "--period", "9", *BASE], "needs --radius"),
        (["--trajectory", "circle", "--radius", "0.5", "--period", "1", *BASE], "outer wheel needs"),
        (["--trajectory", "line", "--speed", "0", *BASE], "forward speed must stay > 0"),
        (["--trajectory", "circle", "--radius", "0.5", "--period", "9", "--q", "1,1", *BASE], "expected 3 comma-separated"),
        (["--trajectory", "circle", "--radius", "0.5", "--period", "9", "--r", "1,0", *BASE], "R must be positive definite"),
    ],
    ids=["negative-radius", "zero-period", "nan", "dt-over-duration", "not-whole", "unknown-trajectory", "unreadable-waypoints", "missing-radius", "too-fast", "zero-speed", "short-q", "singular-r"],
)
def test_bad_input_exits_2_and_writes_nothing(tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "t.npz"
    proc = run("build", *args, "--out", str(out))
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_check_reports_rank() -> None:
    proc = run("check", "--trajectory", "circle", "--radius", "0.5", "--period", "9", "--tf", "27", "--json")
    assert proc.returncode == 0
    assert json.loads(proc.stdout)["rank"] == 3
    proc = run("check", "--trajectory", "line", "--speed", "0", "--tf", "10")
    assert proc.returncode == 1
    assert "rank 2 of 3 (NOT controllable)" in proc.stdout


def test_help_explains() -> None:
    proc = run("build", "--help")
    assert proc.returncode == 0 and "Riccati" in proc.stdout
