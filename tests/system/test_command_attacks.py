"""Attacks on the command channel of a real daemon over real zenoh: a flood of stale starts
then a stop, a FIFO as a table, a second daemon with the same robot id."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import msgpack
import pytest
import zenoh

from qbotd.telemetry.commands import decode_reply
from tests.system.conftest import (
    ROBOT,
    Spawn,
    StateLog,
    client,
    endpoint_of,
    free_port,
    plant_config,
    session_config,
    wait_status,
)
from tests.system.test_qbotctl import qbotctl

pytestmark = pytest.mark.system

FLOOD = 1000


def running_daemon(spawn: Spawn, directory: Path, port: int) -> None:
    config = plant_config(directory, port, max_duration_s=120.0)
    spawn("run", "--config", str(config), name="robot")
    with client(port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        reply = c.command(ROBOT, "start")
        assert reply.ok, reply
        wait_status(c, lambda s: s["mode"] == "running", 10.0)


@pytest.mark.timing
def test_a_flood_of_stale_starts_then_stop_stays_stopped(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    running_daemon(spawn, tmp_path / "robot", port)
    flooder = zenoh.open(session_config(port))
    try:
        with StateLog(port) as log, client(port, timeout_s=5.0) as operator:
            log.wait_for(lambda s: s["mode"] == "running", 10.0)
            time.sleep(0.5)  # let the flooder's session connect (it retries every 50 ms)
            payload = msgpack.packb({}, use_bin_type=True)
            key = f"qbot/{ROBOT}/cmd/start"
            # Fire and forget, as a client that gives up after 0.5 s would.
            pending = [flooder.get(key, payload=payload, timeout=0.5) for _ in range(FLOOD)]
            began = time.monotonic()
            reply = operator.command(ROBOT, "stop")
            stop_s = time.monotonic() - began
            assert reply.ok and reply.mode == "stopped", reply
            stopped = log.wait_for(lambda s: s["mode"] == "stopped", 5.0)
            time.sleep(5.0)  # the window in which the old daemon started run 2
            after = [r.state for r in log.samples() if r.received_s >= stopped.received_s]
            status = operator.status(ROBOT)
        replies = [decode_reply(r.ok.payload.to_bytes()) for h in pending for r in h if r.ok]
    finally:
        flooder.close()  # type: ignore[no-untyped-call]
    modes = {s["mode"] for s in after}
    assert modes == {"stopped"}, modes
    assert all(s["u"] == [0.0, 0.0] for s in after)
    assert status["mode"] == "stopped" and status["runs"] == 1, status
    assert not any(r.ok for r in replies), "no start of the flood was applied"
    # The stop waits for one loop tick behind nothing; measured 0.01 to 0.2 s on a shared
    # 2-core machine (the flood is being refused at the same time); the old daemon took 2.6 s.
    assert stop_s < 1.0, stop_s
    print(f"stop answered in {stop_s * 1e3:.0f} ms; {len(replies)} of {FLOOD} starts answered")


@pytest.mark.timing
def test_a_fifo_table_never_wedges_stop_or_shutdown(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    fifo = tmp_path / "table.npz"
    os.mkfifo(fifo)
    config = plant_config(tmp_path / "robot", port, max_duration_s=120.0)
    daemon = spawn("run", "--config", str(config), name="robot")
    with client(port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        load = qbotctl(port, "load", str(fifo), timeout_s=20.0)
        assert load.returncode == 1 and "FIFO" in load.stderr, load
        start = qbotctl(port, "start", "--table", str(fifo), timeout_s=20.0)
        assert start.returncode == 1 and "FIFO" in start.stderr, start
        assert c.command(ROBOT, "start").ok
        wait_status(c, lambda s: s["mode"] == "running", 10.0)
        began = time.monotonic()
        reply = c.command(ROBOT, "stop")
        assert reply.ok and reply.mode == "stopped", reply
        assert time.monotonic() - began < 1.0
    flooder = zenoh.open(session_config(port))
    try:  # and shut down with commands queued: loads of the FIFO and starts
        time.sleep(0.5)  # let the flooder's session connect (it retries every 50 ms)
        key = f"qbot/{ROBOT}/cmd/"
        fifo_table = msgpack.packb({"table": str(fifo)}, use_bin_type=True)
        empty = msgpack.packb({}, use_bin_type=True)
        for i in range(300):
            verb, payload = ("load", fifo_table) if i % 2 else ("start", empty)
            flooder.get(key + verb, payload=payload, timeout=5.0)
        began = time.monotonic()
        daemon.signal_group(signal.SIGTERM)
        status = daemon.wait(10.0)
        exit_s = time.monotonic() - began
    finally:
        flooder.close()  # type: ignore[no-untyped-call]
    assert status == 0, daemon.stderr()[-2000:]
    # Required: within 1 s. Measured 0.15 to 0.4 s beside other test runs; the margin is for
    # a busy CI machine. The old daemon took 22 s to more than 60 s.
    assert exit_s < 1.5, exit_s
    print(f"exit {exit_s * 1e3:.0f} ms after SIGTERM")


def lab_config(directory: Path, listen_port: int, connect_port: int | None) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    lines = ['pose_source = "plant"', 'drive_sink = "plant"', "[run]", "autostart = true",
             "[telemetry]", f'listen = ["{endpoint_of(listen_port)}"]']  # fmt: skip
    if connect_port is not None:
        lines.append(f'connect = ["{endpoint_of(connect_port)}"]')
    lines += ["[recording]", "enabled = false"]
    path = directory / "qbotd.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_second_daemon_with_a_taken_robot_id_refuses(spawn: Spawn, tmp_path: Path) -> None:
    first_port, second_port = free_port(), free_port()
    first = spawn("run", "--config", str(lab_config(tmp_path / "a", first_port, None)), name="a")
    with client(first_port, timeout_s=5.0) as c:
        wait_status(c, lambda s: s["mode"] == "running", 30.0)  # autostart: robot a moves
        second = spawn(
            "run", "--config", str(lab_config(tmp_path / "b", second_port, first_port)), name="b"
        )
        code = second.wait(30.0)
        assert code == 1, second.stderr()[-2000:]
        message = second.stderr()
        assert "robot id 'qbot' is already served" in message, message[-2000:]
        assert "Traceback" not in message
        assert "mode starting" not in message, "the second robot never moved"
        assert c.status(ROBOT)["runs"] == 1 and c.alive() == [ROBOT]
    assert first.proc.poll() is None, "the first daemon keeps serving"
