"""The --help of qbotd sim (--view), calibrate and compare-gains ends with an example; the
compare-gains one on the shipped table runs as written."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys

import pytest


def qbotd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "qbotd", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    ("command", "example"),
    [
        ("sim", "  qbotd sim --view"),
        ("calibrate", "  qbotd calibrate run.rrd --out robot.toml"),
        ("compare-gains", "  qbotd compare-gains --table builtin:circle_r0.5_T9"),
    ],
)
def test_help_ends_with_an_example(command: str, example: str) -> None:
    proc = qbotd(command, "--help")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.rstrip().splitlines()
    start = max(i for i, line in enumerate(lines) if line.startswith("example"))
    options = max(i for i, line in enumerate(lines) if line.startswith("  --"))
    assert options < start  # the example comes last, after every option
    assert example in lines[start:], proc.stdout  # kept line for line, not rewrapped


def test_the_compare_gains_example_runs() -> None:
    example = next(
        line.strip()
        for line in qbotd("compare-gains", "--help").stdout.splitlines()
        if line.startswith("  qbotd compare-gains --table builtin:")
    )
    argv = shlex.split(example)[1:]
    proc = qbotd(*argv, "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["table"]["mode"] == report["network"]["mode"] == "finished"
