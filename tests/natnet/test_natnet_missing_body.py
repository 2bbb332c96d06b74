"""A rigid body id that never appears in the stream: logged, named in refusals, and a
start-up that fails with the diagnosis instead of idling (issue 9, defect 16).

The simulated Motive streams rigid body 5 ("other"); the daemon is configured for 7.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from drivers.hal import Pose2D
from drivers.natnet.client import NatNetClient
from drivers.natnet.diagnosis import FIRST_LOG_S
from drivers.natnet.sim import CircleTruth, MotiveServer
from drivers.plant import DiffDrivePlant
from drivers.plant_driver import PlantBase
from drivers.pose.source import MocapPoseSource
from drivers.sim.world import WorldParams, WorldSim
from qbotd.config import Config
from qbotd.control.table_source import open_table
from qbotd.runtime.daemon import Daemon, Request
from tests.natnet.conftest import wait_until

STREAMED, WANTED = 5, 7


@pytest.fixture
def other_body() -> Iterator[MotiveServer]:
    server = MotiveServer(CircleTruth(0.5, 9.0), command_port=0, data_port=0,
                          rigid_body_id=STREAMED, rigid_body_name="other")  # fmt: skip
    server.start()
    yield server
    server.stop()


def test_the_client_logs_what_the_stream_contains_rate_limited(
    other_body: MotiveServer, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING, logger="drivers.natnet.client")
    period_s = 0.5
    client = NatNetClient("127.0.0.1", command_port=other_body.command_address[1], data_port=0,
                          rigid_body_id=WANTED, diagnosis_log_period_s=period_s)  # fmt: skip
    started = time.monotonic()
    client.start()
    try:
        def logged() -> list[str]:
            return [r.getMessage() for r in caplog.records if r.name == "drivers.natnet.client"]

        assert wait_until(lambda: len(logged()) >= 2, FIRST_LOG_S + 10.0)
        elapsed_s = time.monotonic() - started
        lines = logged()
    finally:
        client.close()
    assert all(f"rigid body {WANTED} is not in the frames" in line for line in lines)
    assert all(f"streaming ids seen: {STREAMED} 'other'" in line for line in lines)
    # rate-limited: the first after FIRST_LOG_S, then at most one per period
    assert elapsed_s >= FIRST_LOG_S
    assert len(lines) <= 1 + (elapsed_s - FIRST_LOG_S) / period_s + 1


def test_no_log_when_the_body_is_there_or_logging_is_off(
    other_body: MotiveServer, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING, logger="drivers.natnet.client")
    port = other_body.command_address[1]
    clients = [
        NatNetClient("127.0.0.1", command_port=port, data_port=0, rigid_body_id=STREAMED,
                     diagnosis_log_period_s=0.2),
        NatNetClient("127.0.0.1", command_port=port, data_port=0, rigid_body_id=WANTED,
                     diagnosis_log_period_s=0.0),
    ]  # fmt: skip
    started = time.monotonic()
    for client in clients:
        client.start()
    try:
        # past the first diagnosis (FIRST_LOG_S) and a few periods of the first client
        assert wait_until(
            lambda: all(c.stats().frames > 0 for c in clients)
            and time.monotonic() - started > FIRST_LOG_S + 1.0,
            FIRST_LOG_S + 10.0,
        )
    finally:
        for client in clients:
            client.close()
    assert not [r for r in caplog.records if r.name == "drivers.natnet.client"]


def test_start_refusal_names_the_rigid_body_and_what_the_stream_carries(
    other_body: MotiveServer,
) -> None:
    client = NatNetClient("127.0.0.1", command_port=other_body.command_address[1], data_port=0)
    source = MocapPoseSource(client, WANTED)
    client.start()
    try:
        assert wait_until(lambda: client.model_definitions() is not None and client.stats().frames)
        daemon = Daemon(Config(), open_table("builtin:circle_r0.5_T9"),
                        PlantBase(DiffDrivePlant(pose=Pose2D(0.4, 0.0, 1.57))), source)  # fmt: skip
        now = time.monotonic()
        daemon.tick(now)
        for request in (Request("start"), Request("start", check_gate=False)):
            refusal = daemon.apply_now(request, now)
            assert refusal is not None and refusal.startswith("refused: no valid pose: ")
            assert f"rigid body {WANTED} is not tracked" in refusal
            assert f"streaming ids seen: {STREAMED} 'other'" in refusal
        assert daemon.runs == 0
    finally:
        source.close()


def write_config(path: Path, world: WorldSim, **natnet: object) -> Path:
    values = "".join(f"{k} = {v}\n" for k, v in natnet.items())
    path.write_text(
        'pose_source = "natnet"\ndrive_sink = "kobuki"\n'
        f'[kobuki]\nport = "{world.params.link_path}"\nconnect_timeout_s = 5.0\n'
        f"[natnet]\ncommand_port = {world.command_port}\ndata_port = 0\n"
        f"rigid_body_id = {WANTED}\n{values}"
        "[run]\nautostart = true\n[telemetry]\nenabled = false\n[recording]\nenabled = false\n"
    )
    return path


class NotifySocket:
    """A service manager's notify socket: collects what the daemon sends."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.path)
        self.sock.settimeout(0.1)
        self.lines: list[str] = []

    def drain(self) -> list[str]:
        while True:
            try:
                self.lines += self.sock.recv(4096).decode().splitlines()
            except TimeoutError:
                return self.lines


@pytest.fixture
def world_with_other_body(tmp_path: Path) -> Iterator[WorldSim]:
    params = WorldParams(link_path=str(tmp_path / "kobuki"), rigid_body_id=STREAMED)
    with WorldSim(params) as world:
        yield world


@pytest.mark.system
@pytest.mark.timing  # the client's first diagnosis (3 s after its start) must precede the limit
def test_qbotd_run_fails_naming_the_missing_body_instead_of_idling(
    tmp_path: Path, world_with_other_body: WorldSim
) -> None:
    world = world_with_other_body
    # The first diagnosis was logged 2.99 s after the server info (idle machine); the limit
    # runs from the first tick, after that: 6 s leaves a 3 s margin for a loaded machine.
    config = write_config(tmp_path / "robot.toml", world, first_pose_timeout_s=6.0)
    notify = NotifySocket(tmp_path / "notify.sock")
    env = {**os.environ, "NOTIFY_SOCKET": notify.path}
    proc = subprocess.Popen([sys.executable, "-m", "qbotd", "run", "--config", str(config)],
                            stderr=subprocess.PIPE, text=True, env=env)  # fmt: skip
    try:
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = notify.drain()
    assert proc.returncode == 1, stderr
    assert world.firmware.active_command().speed_mmps == 0
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("qbotd run: cannot start: no valid pose within 6 s: ")
    assert f"rigid body {WANTED} is not in the frames (streaming ids seen: {STREAMED} 'qbot')" in last
    assert "Traceback" not in stderr
    # the NatNet client's thread logged the diagnosis; systemd saw why, never READY
    assert any(
        "WARNING drivers.natnet.client" in line
        and f"rigid body {WANTED} is not in the frames (streaming ids seen: {STREAMED}" in line
        for line in stderr.splitlines()
    )
    assert "READY=1" not in lines
    assert any(
        line.startswith("STATUS=waiting for a valid pose: ") and f"rigid body {WANTED}" in line
        for line in lines
    )


@pytest.mark.system
def test_first_pose_timeout_zero_waits_and_keeps_saying_why(
    tmp_path: Path, world_with_other_body: WorldSim
) -> None:
    world = world_with_other_body
    config = write_config(tmp_path / "robot.toml", world, first_pose_timeout_s=0.0)
    notify = NotifySocket(tmp_path / "notify.sock")
    env = {**os.environ, "NOTIFY_SOCKET": notify.path}
    proc = subprocess.Popen([sys.executable, "-m", "qbotd", "run", "--config", str(config)],
                            stderr=subprocess.DEVNULL, env=env)  # fmt: skip
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not any(
            line.startswith("STATUS=waiting for a valid pose") for line in notify.drain()
        ):
            assert proc.poll() is None
        # well past what a limit of a few seconds would allow, it still waits
        time.sleep(5.0)
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "READY=1" not in notify.drain()


class StatusLines:
    """Collects STATUS= texts (stands in for the notify socket, which is tested above)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def status(self, text: str) -> bool:
        self.lines.append(text)
        return True


class Untracked:
    """A pose source explaining itself, as MocapPoseSource does."""

    reason = "rigid body 7 is not tracked: rigid body 7 is not in the frames"

    def untracked_reason(self) -> str:
        return self.reason


def test_first_pose_wait_reports_on_change_at_most_once_a_second_then_fails() -> None:
    from qbotd.runtime.pose_wait import POSE_WAIT_STATUS_PERIOD_S, FirstPoseWait

    sink, source = StatusLines(), Untracked()
    wait = FirstPoseWait(sink, limit_s=5.0)
    ticks = [i * 0.01 for i in range(499)]  # 100 Hz up to 4.98 s
    assert all(wait.update(t, source) is None for t in ticks[:300])
    assert sink.lines == [f"waiting for a valid pose: {source.reason}"]  # unchanged: said once
    source.reason = "rigid body 7 is not tracked: Motive streams it as not tracked (occluded)"
    assert all(wait.update(t, source) is None for t in ticks[300:])
    assert len(sink.lines) == 2 and sink.lines[1].endswith("(occluded)")
    failure = wait.update(5.0, source)
    assert failure == f"no valid pose within 5 s: {source.reason}" and sink.lines[-1] == failure
    assert POSE_WAIT_STATUS_PERIOD_S == 1.0
    forever = FirstPoseWait(StatusLines(), limit_s=0.0)
    assert all(forever.update(t * 0.5, source) is None for t in range(1000))
    generic = FirstPoseWait(sink, limit_s=1.0)
    assert generic.update(0.0, object()) is None
    assert generic.update(1.0, object()) == "no valid pose within 1 s: the robot is not tracked"
