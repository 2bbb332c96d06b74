"""Long work shows progress on stderr, never in the --json summary on stdout: the table build
(a line every PROGRESS_EVERY_S of wall time) and the network fit (its plan, then each
entry's restarts counting the entries done); --quiet silences both."""

from __future__ import annotations

import io
import json
import logging
import subprocess
import sys
from pathlib import Path

import pytest

from gains.progress import IntegrationProgress

TABLES = Path(__file__).resolve().parents[2] / "gains" / "tables"

# 300 s at dt 0.01 takes about 2 s (measured unloaded) and prints a progress line every
# 0.05 s: two lines need only 0.1 s, so any machine shows them; the 1500 s build this
# replaced needed the default 2 s period and took four times as long
LONG_BUILD = ["build", "--trajectory", "circle", "--radius", "0.5", "--period", "9",
              "--duration", "300", "--dt", "0.01", "--progress-every", "0.05", "--json"]  # fmt: skip


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gains", *args], capture_output=True, text=True, timeout=300
    )


def test_a_long_build_shows_progress_on_stderr_not_in_json(tmp_path: Path) -> None:
    proc = run(*LONG_BUILD, "--out", str(tmp_path / "long.npz"))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["samples"] == 30_001  # stdout: the summary alone
    lines = proc.stderr.splitlines()
    assert len(lines) >= 2 and all(
        line.startswith("build: Riccati integrated from 300 s back to ") for line in lines
    ), proc.stderr
    quiet = run(*LONG_BUILD, "--out", str(tmp_path / "quiet.npz"), "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert json.loads(quiet.stdout)["samples"] == 30_001


def test_the_build_progress_prints_once_a_period() -> None:
    now = [0.0]
    out = io.StringIO()
    progress = IntegrationProgress(100.0, every_s=2.0, stream=out, clock=lambda: now[0])
    for step in range(100):  # the integration from 100 s to 1 s, 0.1 s of wall time a step
        now[0] = 0.1 * (step + 1)
        progress(100.0 - step)
    assert progress.lines == 5  # at 2, 4, 6, 8 and 10 s of wall time
    first = out.getvalue().splitlines()[0]
    assert first == "build: Riccati integrated from 100 s back to 81.0 s (19 %), 2.0 s"


def test_without_a_stream_the_build_progress_is_logged(caplog: pytest.LogCaptureFixture) -> None:
    now = [0.0]
    progress = IntegrationProgress(10.0, every_s=1.0, clock=lambda: now[0])
    with caplog.at_level(logging.INFO, logger="gains.progress"):
        now[0] = 1.5
        progress(4.0)
    assert [r.getMessage() for r in caplog.records] == [
        "build: Riccati integrated from 10 s back to 4.0 s (60 %), 1.5 s"
    ]


def test_fit_nn_progress_goes_to_stderr_beside_json(tmp_path: Path) -> None:
    fit = ["fit-nn", str(TABLES / "circle_r0.5_T9.npz"), "--out", str(tmp_path / "n.nn.npz"),
           "--epochs", "5", "--restarts", "1", "--stride", "20", "--jobs", "2", "--json"]  # fmt: skip
    proc = run(*fit)
    assert proc.returncode in (0, 1), proc.stderr
    assert json.loads(proc.stdout)["out"] == str(tmp_path / "n.nn.npz")
    lines = proc.stderr.splitlines()
    plan = "fit-nn: fitting 6 entries in 2 worker processes, each up to 1 restarts of 5 epochs"
    assert lines[0] == plan
    done = [line.rsplit("done ", 1)[1] for line in lines if "done (" in line]
    assert done == [f"({n} of 6 entries)" for n in range(1, 7)]
