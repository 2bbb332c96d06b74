"""The sim and probe CLIs in separate processes: probe poses equal the simulator's truth."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from drivers.pose.projection import wrap_angle
from tests.natnet.conftest import SimProcess, free_udp_port


def run_probe(*args: str, timeout_s: float = 20.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "drivers.natnet.probe", *args],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


@pytest.mark.system
@pytest.mark.parametrize("version", ["3.0", "4.1"])
@pytest.mark.parametrize("multicast", [False, True], ids=["unicast", "multicast"])
def test_probe_prints_the_simulators_truth(
    sim_process: Callable[..., SimProcess], tmp_path: Path, version: str, multicast: bool
) -> None:
    log = tmp_path / "truth.jsonl"
    data_port = free_udp_port()
    group = f"239.255.42.{100 + data_port % 150}"
    mode = ["--multicast", group] if multicast else []
    sim = sim_process(
        "--command-port",
        "0",
        "--data-port",
        str(data_port),
        "--version",
        version,
        "--rigid-body-id",
        "3",
        "--radius",
        "0.7",
        "--period",
        "4",
        "--truth-log",
        str(log),
        *mode,
    )
    assert sim.fields["version"] == version
    result = run_probe(
        "--server",
        "127.0.0.1",
        "--command-port",
        str(sim.command_port),
        "--data-port",
        str(data_port),
        "--rigid-body-id",
        "3",
        "--count",
        "40",
        *mode,
    )
    assert result.returncode == 0, result.stderr
    records = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(records) == 40
    sim.stop()
    truth = {r["frame"]: r for r in map(json.loads, log.read_text().splitlines())}
    for record in records:
        assert record["valid"] and record["natnet_version"] == version
        # the simulator stamps mid-exposure 5 ms before transmit (its --latency), plus 0.5 ms
        # of network allowance; the help promises this field (issue 9, defect 18)
        assert record["latency_s"] == pytest.approx(0.0055, abs=1e-4)
        assert record["latency_source"] == "server" and record["foreign"] == 0
        expected = truth[record["frame"]]
        assert abs(record["x"] - expected["x"]) < 1e-5
        assert abs(record["y"] - expected["y"]) < 1e-5
        assert abs(wrap_angle(record["yaw"] - expected["theta"])) < 1e-5
        # The truth is the analytic circle at t = frame / rate.
        t = record["frame"] / 120.0
        assert expected["t"] == pytest.approx(t, abs=1e-9)
        assert record["x"] == pytest.approx(0.7 * math.cos(2 * math.pi * t / 4), abs=1e-5)


@pytest.mark.system
@pytest.mark.timing  # the probe process must start and read 5 frames inside a 3 s dropout
def test_stdin_dropout_clears_the_valid_bit(sim_process: Callable[..., SimProcess]) -> None:
    sim = sim_process("--command-port", "0", "--data-port", str(free_udp_port()))
    assert sim.send("dropout 3") == "OK dropout 3"
    result = run_probe(
        "--server",
        "127.0.0.1",
        "--command-port",
        str(sim.command_port),
        "--rigid-body-id",
        "1",
        "--count",
        "5",
    )
    assert result.returncode == 0, result.stderr
    records = [json.loads(line) for line in result.stdout.splitlines()]
    assert all(not r["valid"] and r["x"] is None for r in records)
    assert sim.send("noise maybe").startswith("ERROR")
    assert sim.send("remove") == "OK remove"
    assert sim.send("restore") == "OK restore"
    assert sim.send("noise off") == "OK noise off"
    assert sim.send("silence 0.1") == "OK silence 0.1"


@pytest.mark.system
def test_probe_explains_silence() -> None:
    result = run_probe(
        "--server",
        "127.0.0.1",
        "--command-port",
        str(free_udp_port()),
        "--rigid-body-id",
        "1",
        "--count",
        "1",
        "--timeout",
        "2",
    )
    assert result.returncode == 1
    assert "no NAT_SERVERINFO" in result.stderr and "Local Interface" in result.stderr


@pytest.mark.system
def test_sim_exits_cleanly_on_sigterm_and_sigint(sim_process: Callable[..., SimProcess]) -> None:
    for sig in (signal.SIGTERM, signal.SIGINT):
        sim = sim_process("--command-port", "0", "--data-port", str(free_udp_port()))
        sim.proc.send_signal(sig)
        assert sim.proc.wait(timeout=5) == 0


@pytest.mark.parametrize(
    "args",
    [
        ["--command-port", "x"],
        ["--command-port", "0", "--version", "9.9"],
        ["--command-port", "0", "--drop", "2"],
        ["--command-port", "0", "--multicast", "239.1.1.1", "--data-port", "0"],
        [],
    ],
)
def test_sim_rejects_bad_arguments(args: list[str]) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "drivers.natnet.sim", *args],
        capture_output=True,
        text=True,
        timeout=20,
        check=False,
    )
    assert result.returncode == 2 and "error" in result.stderr


def test_help_documents_the_runtime_commands() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "drivers.natnet.sim", "--help"],
        capture_output=True,
        text=True,
        timeout=20,
        check=True,
    )
    for word in ("dropout S", "silence S", "remove", "restore", "noise on|off", "READY"):
        assert word in result.stdout
    probe = run_probe("--help")
    assert probe.returncode == 0 and "--rigid-body-id" in probe.stdout
    assert "latency_s" in probe.stdout.replace("\n", " ")
    unresolvable = run_probe("--server", "motive.invalid", "--rigid-body-id", "1")
    assert unresolvable.returncode == 1 and "cannot resolve 'motive.invalid'" in unresolvable.stderr
    assert "Traceback" not in unresolvable.stderr
    assert (
        run_probe("--server", "127.0.0.1", "--rigid-body-id", "1", "--count", "0").returncode == 2
    )
