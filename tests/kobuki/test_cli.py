"""The mock firmware and probe CLIs, as processes (deploy/KOBUKI.md)."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from drivers.kobuki.commands import BaseControl
from drivers.kobuki.convert import speed_radius_from_velocity
from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.events import KobukiEvent
from drivers.kobuki.firmware import KobukiFirmware
from tests.kobuki.conftest import wait_for

pytestmark = pytest.mark.system

PROBE_KEYS = {"timestamp_ms", "left_encoder", "right_encoder", "bumper", "wheel_drop", "cliff",
              "charger", "battery_v", "heading_rad", "left_pwm", "right_pwm"}


def read_line(proc: subprocess.Popen[str], timeout_s: float) -> str:
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], timeout_s)
    assert ready, "no line from the process in time"
    return proc.stdout.readline()


class Mock:
    def __init__(self, link: Path, *extra: str) -> None:
        self.link = link
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "drivers.kobuki.mock", "--link", str(link), *extra],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        line = read_line(self.proc, 10.0)
        assert line.startswith("READY "), line
        self.device = line.split(" ", 1)[1].strip()

    def send(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def stop(self, sig: int = signal.SIGTERM) -> int:
        self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=5.0)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()


@pytest.fixture
def mock(tmp_path: Path) -> Iterator[Mock]:
    m = Mock(tmp_path / "kobuki")
    yield m
    if m.proc.poll() is None:
        m.stop()


def run(*args: str, timeout_s: float = 20.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True,
                          timeout=timeout_s, check=False)


def test_mock_help_documents_the_stdin_language() -> None:
    out = run("drivers.kobuki.mock", "--help")
    assert out.returncode == 0
    for verb in ("garbage", "corrupt", "false_header", "silence", "unplug", "bumper", "cliff",
                 "wheel_drop", "overcurrent", "READY"):
        assert verb in out.stdout


@pytest.mark.parametrize("args", [["--latency", "-1"], ["--link"], ["--pose", "1,2"],
                                  ["--watchdog", "nan"]])
def test_mock_rejects_bad_arguments(args: list[str], tmp_path: Path) -> None:
    extra = [] if args == ["--link"] else ["--link", str(tmp_path / "k")]
    out = run("drivers.kobuki.mock", *extra, *args)
    assert out.returncode == 2 and "error" in out.stderr


def test_mock_link_in_a_missing_directory_exits_2(tmp_path: Path) -> None:
    out = run("drivers.kobuki.mock", "--link", str(tmp_path / "no" / "k"))
    assert out.returncode == 2 and "does not exist" in out.stderr


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_mock_serves_and_exits_cleanly(sig: int, tmp_path: Path) -> None:
    m = Mock(tmp_path / "kobuki")
    assert os.readlink(m.link) == m.device
    assert m.stop(sig) == 0
    assert not os.path.lexists(m.link)


def test_mock_stdin_faults_reach_the_driver(mock: Mock) -> None:
    log: list[KobukiEvent] = []
    with KobukiBase.from_url(str(mock.link)) as base:
        assert base.wait_online(3.0)

        def seen(kinds: set[str]) -> bool:
            log.extend(base.events())
            return kinds <= {e.kind for e in log}

        mock.send("bumper press left")
        mock.send("cliff on")
        assert wait_for(lambda: seen({"bumper_pressed", "cliff"}), 2.0)
        mock.send("no_such_command 1")
        mock.send("status")
        status = json.loads(read_line(mock.proc, 5.0))
        assert status["packets_sent"] > 0 and status["device"] == mock.device
        mock.send("garbage 50")
        mock.send("corrupt 2")
        assert wait_for(lambda: base.health().packets_dropped >= 2, 2.0)
        mock.send("unplug 0.3")
        assert wait_for(lambda: seen({"offline"}), 2.0)
        assert wait_for(lambda: base.health().online and base.health().reconnects >= 1, 3.0)


@pytest.mark.timing
def test_probe_prints_json_at_50_hz(mock: Mock) -> None:
    out = run("drivers.kobuki.probe", "--port", str(mock.link), "--seconds", "3")
    assert out.returncode == 0, out.stderr
    rows = [json.loads(line) for line in out.stdout.splitlines()]
    assert rows and all(set(r) >= PROBE_KEYS for r in rows)
    span_s = rows[-1]["received_s"] - rows[0]["received_s"]
    rate_hz = (len(rows) - 1) / span_s
    stamps = [r["timestamp_ms"] for r in rows]
    steps = {(b - a) % 65536 for a, b in zip(stamps, stamps[1:], strict=False)}
    print(f"\nprobe: {len(rows)} lines, {rate_hz:.2f} Hz, timestamp steps {sorted(steps)}")
    assert 48.0 <= rate_hz <= 52.0
    assert steps == {20}, "every packet printed, none lost"


@pytest.mark.parametrize(("v", "omega"), [(0.2, 0.5), (-0.2, 0.5), (0.0, 1.0), (0.15, 0.0)])
def test_probe_drive_sends_the_official_conversion(v: float, omega: float,
                                                   firmware: KobukiFirmware, link: str) -> None:
    out = run("drivers.kobuki.probe", "--port", link, f"--drive={v},{omega}",
              "--seconds", "0.5")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip()
    sent = [r.command for r in firmware.received() if isinstance(r.command, BaseControl)]
    expected = BaseControl(*speed_radius_from_velocity(v, omega))
    assert expected in sent
    assert set(sent) <= {expected, BaseControl(0, 0)}
    assert sent[-1] == BaseControl(0, 0), "the probe ends with a stop"
    assert wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 1.0)


@pytest.mark.parametrize("args", [["--drive", "1,0"], ["--drive", "x"], ["--seconds", "-1"], []])
def test_probe_rejects_bad_arguments(args: list[str]) -> None:
    port = [] if args == [] else ["--port", "loop://"]
    out = run("drivers.kobuki.probe", *port, *args)
    assert out.returncode == 2 and "error" in out.stderr


def test_probe_without_feedback_exits_1(tmp_path: Path) -> None:
    out = run("drivers.kobuki.probe", "--port", str(tmp_path / "absent"), "--connect-timeout",
              "0.5")
    assert out.returncode == 1 and "no feedback" in out.stderr


def test_probe_piped_into_head_ends_quietly_and_stops_the_base(
    firmware: KobukiFirmware, link: str
) -> None:
    # As in deploy/KOBUKI.md: python -m drivers.kobuki.probe ... | head -3
    proc = subprocess.Popen(
        [sys.executable, "-m", "drivers.kobuki.probe", "--port", link, "--drive=0.1,0",
         "--seconds", "10"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        lines = [read_line(proc, 10.0) for _ in range(3)]
        assert all(json.loads(line) for line in lines)
        assert proc.stdout is not None
        proc.stdout.close()  # what head does after its third line
        assert proc.wait(timeout=10.0) == 0
        assert proc.stderr is not None
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert wait_for(lambda: firmware.active_command() == BaseControl(0, 0), 1.0)
