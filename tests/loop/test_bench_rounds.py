"""``qbotd bench --rounds/--against``: jobs one at a time, two configs alternating, each
figure's spread and each B over the A before it; through the real process as well."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from qbotd.bench.render import render_rounds
from qbotd.bench.rounds import FIGURES, figures_of, spread, summarise


def job(daemon: float, world: float, wakes: float) -> dict[str, object]:
    return {
        "cpu": [{"process": "daemon", "cores": daemon, "thread_wakes_hz": {"main": 200.0}},
                {"process": "world", "cores": world}],  # fmt: skip
        "job_cores": daemon + world,
        "job_wakes_hz": wakes,
        "latency": {"ratio_p50": 1.2},
        "flood": {"error": "TimeoutError: no status"},
        "summary": {"overruns": 0, "mode": "finished"},
    }


def test_one_jobs_figures_and_a_failed_part_left_out() -> None:
    f = figures_of(job(0.1, 0.05, 800.0))
    assert f["daemon_over_world"] == pytest.approx(2.0)
    assert f["latency_p50_ratio"] == 1.2 and f["flood_tick_rate_hz"] is None
    assert f["loop_wakes_hz"] == 200.0
    assert set(f) == {key for key, _ in FIGURES}
    assert figures_of({})["daemon_over_world"] is None  # a job that measured nothing


def test_spread_skips_what_is_missing() -> None:
    assert spread([3.0, None, 1.0, float("nan"), 2.0]) == {"median": 2.0, "min": 1.0,
                                                            "max": 3.0, "n": 3}  # fmt: skip
    assert spread([None]) == {"median": None, "min": None, "max": None, "n": 0}


def test_each_b_is_compared_with_the_a_just_before_it() -> None:
    runs = []
    for r, (a, b) in enumerate([(0.10, 0.09), (0.20, 0.18), (0.12, 0.06)]):
        for label, daemon in (("defaults", a), ("b.toml", b)):
            runs.append({"round": r + 1, "config": label, "mode": "finished",
                         **figures_of(job(daemon, 0.05, 800.0))})  # fmt: skip
    result = summarise(runs, ["defaults", "b.toml"], 3)
    assert result["spread"]["defaults"]["daemon_cores"]["median"] == pytest.approx(0.12)
    # paired: 0.9, 0.9, 0.5, though the medians alone say 0.09 / 0.12 = 0.75
    assert result["paired_ratio"]["daemon_cores"]["median"] == pytest.approx(0.9)
    assert result["paired_ratio"]["daemon_cores"]["min"] == pytest.approx(0.5)
    text = render_rounds(result)
    assert "3 rounds: A = defaults | B = b.toml" in text and "B / A, paired" in text
    assert "0.900 (0.500-0.900)" in text


def qbotd_bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "qbotd", "bench", *args],
                          capture_output=True, text=True, timeout=240.0)  # fmt: skip


@pytest.mark.parametrize("args", [["--rounds", "0"], ["--against", "no-such.toml"],
                                  ["--config", "no-such.toml"]])  # fmt: skip
def test_bad_rounds_or_configs_exit_2(args: list[str]) -> None:
    proc = qbotd_bench(*args)
    assert proc.returncode == 2 and "qbotd bench:" in proc.stderr


@pytest.mark.system
@pytest.mark.slow
@pytest.mark.timing  # two jobs, one after the other, on wall-clock windows
def test_a_config_against_the_defaults_reaches_its_job(tmp_path: Path) -> None:
    no_warm_up = tmp_path / "no-warm-up.toml"
    no_warm_up.write_text("[daemon]\nwarm_lead_s = 0.0\n")
    proc = qbotd_bench("--against", str(no_warm_up), "--cpu-seconds", "2",
                       "--latency-seconds", "0", "--flood-seconds", "0", "--json")  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout)
    assert result["configs"] == ["defaults", str(no_warm_up)]
    assert [run["config"] for run in result["runs"]] == result["configs"]
    assert all(run["mode"] == "finished" for run in result["runs"]), result["runs"]
    # without the warm-up the loop wakes once a tick, not twice (and for the GIL): its
    # thread's wakes about halve (0.56 seen). The job's as a whole are no test: beside
    # two hogs one run's other threads woke more, and the job's ratio came out 1.10.
    assert result["paired_ratio"]["loop_wakes_hz"]["median"] < 0.8, result
    assert "round 1 of 1: defaults" in proc.stderr
