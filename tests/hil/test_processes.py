"""The daemon as a process against the world simulator process: the main job, SIGTERM, notify."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from qbotd.sim.world_job import WorldProcess, world_process

# Real processes in real time: convergence, exit within 1 s, watchdog pings.
pytestmark = [pytest.mark.system, pytest.mark.timing]


@pytest.mark.alone
def test_main_job_default_case_converges_and_exits_cleanly(tmp_path: Path) -> None:
    # Only the base-silence limit is relaxed (0.1 -> 0.3 s) for shared CI machines; the
    # case, the drivers and the simulators are the defaults.
    relaxed = tmp_path / "relaxed.toml"
    relaxed.write_text("[safety]\nfeedback_timeout_s = 0.3\n")
    proc = subprocess.run(
        [sys.executable, "-m", "qbotd", "sim", "--json", "--no-telemetry", "--no-record", "--config", str(relaxed)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads(proc.stdout)
    assert summary["mode"] == "finished" and summary["faults"] == []
    assert summary["duration_s"] == pytest.approx(27.0, abs=0.02)
    # settled (1 cm, 0.02 rad: tighter than the 2 cm / 0.05 rad asked) and stayed to the end
    assert summary["settle_time_s"] is not None and summary["settle_time_s"] < 24.0
    ex, ey, etheta = summary["final_error"]
    assert (ex**2 + ey**2) ** 0.5 < 0.02 and abs(etheta) < 0.05
    assert summary["loop_rate_hz"] == pytest.approx(100.0, rel=0.01)
    # an isolated overrun can happen on a shared machine (this test runs alone, but the
    # host may not be idle); a streak would have faulted the run, which the mode check
    # above rules out
    assert summary["overruns"] <= 5
    assert not [p for p in tmp_path.iterdir() if p.name != "relaxed.toml"]  # no pty link left


@pytest.fixture
def world(tmp_path: Path) -> Iterator[WorldProcess]:
    with world_process(directory=tmp_path) as w:
        yield w


def write_config(path: Path, world: WorldProcess) -> Path:
    path.write_text(
        f"""
pose_source = "natnet"
drive_sink = "kobuki"
[run]
autostart = true
[kobuki]
port = "{world.link}"
[natnet]
command_port = {world.command_port}
data_port = 0
[telemetry]
enabled = false
[recording]
enabled = false
[safety]
feedback_timeout_s = 0.3
"""
    )
    return path


class StderrLines:
    """Collects a process's stderr on a thread, so tests can wait for a line."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            self.lines.append(line)

    def wait_for(self, needle: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(needle in line for line in self.lines):
                return
            time.sleep(0.02)
        raise AssertionError(f"{needle!r} not seen within {timeout_s} s:\n{''.join(self.lines)[-2000:]}")


def firmware_status(world: WorldProcess) -> dict[str, object]:
    assert world.proc.stdout is not None
    world.send("kobuki status")
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        line = world.proc.stdout.readline()
        if line.startswith("{") and "speed_mmps" in line:
            status: dict[str, object] = json.loads(line)
            return status
    raise AssertionError("no status from the simulator")


def test_sigterm_mid_run_stops_the_base_and_exits_0_quickly(tmp_path: Path, world: WorldProcess) -> None:
    config = write_config(tmp_path / "hil.toml", world)
    proc = subprocess.Popen([sys.executable, "-m", "qbotd", "run", "--config", str(config)], stderr=subprocess.PIPE, text=True)
    log = StderrLines(proc)
    try:
        log.wait_for("mode running", 20.0)
        time.sleep(1.0)
        assert firmware_status(world)["speed_mmps"] != 0
        sent_s = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=5.0) == 0
        elapsed_s = time.monotonic() - sent_s
        assert elapsed_s < 1.0, f"exit took {elapsed_s:.2f} s"
        status = firmware_status(world)
        assert status["speed_mmps"] == 0 and status["radius_mm"] == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_notify_protocol_ready_watchdog_stopping(tmp_path: Path, world: WorldProcess) -> None:
    config = write_config(tmp_path / "hil.toml", world)
    address = str(tmp_path / "notify.sock")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    server.bind(address)
    server.settimeout(0.2)
    env = {**os.environ, "NOTIFY_SOCKET": address, "WATCHDOG_USEC": "300000"}
    proc = subprocess.Popen([sys.executable, "-m", "qbotd", "run", "--config", str(config)], stderr=subprocess.DEVNULL, env=env)
    messages: list[str] = []
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and sum("WATCHDOG=1" in m for m in messages) < 3:
            try:
                messages.append(server.recv(4096).decode())
            except TimeoutError:
                continue
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=5.0) == 0
        while True:
            try:
                messages.append(server.recv(4096).decode())
            except TimeoutError:
                break
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        server.close()
    lines = [line for m in messages for line in m.splitlines()]
    ready = lines.index("READY=1")
    watchdog = lines.index("WATCHDOG=1")
    stopping = lines.index("STOPPING=1")
    assert ready < watchdog < stopping
    assert any(line.startswith("STATUS=") for line in lines)


def test_stop_base_stops_a_base_left_driving(tmp_path: Path, world: WorldProcess) -> None:
    from drivers.kobuki.commands import BaseControl, encode_packet
    from drivers.serial_port import open_port

    port = open_port(str(world.link))
    port.write(encode_packet(BaseControl(200, 0)))  # as a crashed daemon would leave it
    port.close()
    deadline = time.monotonic() + 5.0
    while firmware_status(world)["speed_mmps"] != 200 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert firmware_status(world)["speed_mmps"] == 200
    config = write_config(tmp_path / "hil.toml", world)
    proc = subprocess.run([sys.executable, "-m", "qbotd", "stop-base", "--config", str(config)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert firmware_status(world)["speed_mmps"] == 0


def test_stop_base_without_a_port_fails_clearly(tmp_path: Path) -> None:
    config = tmp_path / "robot.toml"
    config.write_text(f'pose_source = "odometry"\ndrive_sink = "kobuki"\n[kobuki]\nport = "{tmp_path / "absent"}"\n')
    proc = subprocess.run([sys.executable, "-m", "qbotd", "stop-base", "--config", str(config)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 1
    assert "cannot stop the base" in proc.stderr and "Traceback" not in proc.stderr


def test_zenoh_port_in_use_is_a_clear_startup_error(tmp_path: Path) -> None:
    blocker = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    blocker.bind(("127.0.0.1", 0))
    blocker.listen()
    port = blocker.getsockname()[1]
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "qbotd", "sim", "--duration", "1", "--no-record", "--zenoh-listen", f"tcp/127.0.0.1:{port}"],
            capture_output=True, text=True, timeout=60, cwd=tmp_path,
        )
    finally:
        blocker.close()
    assert proc.returncode == 1
    assert "cannot start: cannot open zenoh session" in proc.stderr and "Traceback" not in proc.stderr
    assert not list(tmp_path.iterdir())  # the world simulator was stopped and removed its link
