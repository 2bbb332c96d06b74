"""qbotd.bench.loop as a command: a very short run, JSON shape, and argument errors (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "qbotd.bench.loop", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.timing
def test_short_json_run_reports_every_variant() -> None:
    proc = bench("--seconds", "0.3", "--rates", "200", "--busy-wait-us", "300", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    variants = [r["variant"] for r in doc["results"]]
    assert variants == ["naive", "absolute", "busy-wait"]
    for r in doc["results"]:
        assert r["rate_hz"] == 200.0 and r["ticks"] > 10
        assert r["lateness_p99_s"] is not None and r["compute_p99_s"] > 0.0
    ours = doc["results"][1]
    assert ours["ticks"] + ours["skipped"] == ours["ideal_ticks"] == 60
    assert [row["ours"] for row in doc["ratios_naive_over_ours"]] == ["absolute", "busy-wait"]
    assert "200 Hz" in proc.stderr  # progress goes to stderr


def test_table_output() -> None:
    proc = bench("--seconds", "0.2", "--rates", "100", "--busy-wait-us", "0")
    assert proc.returncode == 0, proc.stderr
    assert "late p99" in proc.stdout and "naive/absolute" in proc.stdout
    assert "busy-wait" not in proc.stdout.split("settings:")[1].split("\n", 1)[1]


@pytest.mark.parametrize(
    "args",
    [
        ["--rates", "0"],
        ["--rates", "2000"],
        ["--rates", "abc"],
        ["--seconds", "-1"],
        ["--busy-wait-us", "20000", "--rates", "100"],
        ["--busy-wait-us", "-5"],
    ],
)
def test_bad_arguments_exit_2(args: list[str]) -> None:
    proc = bench(*args)
    assert proc.returncode == 2 and "error" in proc.stderr


def test_help_explains() -> None:
    proc = bench("--help")
    assert proc.returncode == 0 and "naive" in proc.stdout
