"""Commands to the real daemon over zenoh: fuzzed payloads are refused and move nothing;
the lab access-control config lets operators command and nobody else."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from qbotd.telemetry.commands import decode_reply
from qbotd.telemetry.errors import AccessDeniedError, AuthenticationError
from tests.system.conftest import (
    DEPLOY_ZENOH,
    ROBOT,
    Spawn,
    StateLog,
    client,
    client_when_up,
    free_port,
    plant_config,
    sim_args,
    wait_status,
)
from tests.system.fuzz import malformed_commands

pytestmark = pytest.mark.system

IDLE_CASES = 1200
RUNNING_CASES = 1000
FUZZ_PAUSE_S = 0.003  # a flood would only measure how this shared machine copes with load
SEED_IDLE = 60601
SEED_RUNNING = 60602


def mode_is(*modes: str) -> Callable[[dict[str, Any]], bool]:
    return lambda state: state.get("mode") in modes


@pytest.mark.timing  # state rate / run duration on a shared machine
def test_fuzzed_commands_leave_an_idle_daemon_idle_and_still(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    config = plant_config(tmp_path / "robot", port, max_duration_s=1.5)
    garbage = tmp_path / "robot" / "garbage.npz"
    garbage.write_bytes(b"PK\x03\x04 not a gain table" * 10)
    daemon = spawn("run", "--config", str(config), name="idle")
    with client(port, timeout_s=5.0) as c, StateLog(port) as log:
        wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        first = log.wait_for(lambda s: True, 5.0).state
        # well-formed but impossible: refused by the daemon with a reason, nothing moves
        for verb, args in (
            ("load", {"table": str(garbage)}),
            ("start", {"table": str(tmp_path / "missing.npz")}),
            ("load", {"table": "builtin:no_such_table"}),
        ):
            reply = c.command(ROBOT, verb, args)
            assert not reply.ok and reply.error and reply.mode == "idle", reply
        began = time.monotonic()
        for i, (verb, payload) in enumerate(malformed_commands(SEED_IDLE, IDLE_CASES)):
            reply = decode_reply(c.command_raw(ROBOT, verb, payload))
            assert not reply.ok and isinstance(reply.error, str) and reply.error, (verb, payload)
            if i % 200 == 0:
                assert c.status(ROBOT)["mode"] == "idle"
        fuzz_s = time.monotonic() - began
        status = c.status(ROBOT)
        assert status["mode"] == "idle" and status["runs"] == 0
        assert status["telemetry"]["commands_rejected"] >= IDLE_CASES
        assert status["telemetry"]["commands_handled"] == 3
        time.sleep(0.1)
        samples = [r.state for r in log.samples()]
        assert len(samples) > 50 * fuzz_s, "state kept flowing at the loop rate"
        assert {s["mode"] for s in samples} == {"idle"}
        assert all(s["u"] == [0.0, 0.0] for s in samples), "never commanded to move"
        assert all(s["pose"] == first["pose"] for s in samples), "never moved"
        print(f"{IDLE_CASES} malformed commands in {fuzz_s:.1f} s")

        # and a valid start after all that runs normally
        reply = c.command(ROBOT, "start")
        assert reply.ok and reply.mode == "starting", reply
        log.wait_for(mode_is("running"), 10.0)
        log.wait_for(mode_is("finished"), 10.0)
        assert wait_status(c, lambda s: s["mode"] == "finished", 5.0)["runs"] == 1
    daemon.signal_group(signal.SIGTERM)
    assert daemon.wait(10.0) == 0


@pytest.mark.timing  # state rate / run duration on a shared machine
def test_fuzzed_commands_never_disturb_a_running_sim(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    duration_s = 10.0
    sim = spawn(*sim_args(tmp_path, port, duration_s, "--no-record"), name="sim")
    sent = 0
    with StateLog(port) as log, client(port, timeout_s=5.0) as c:
        log.wait_for(mode_is("running"), 30.0)
        for verb, payload in malformed_commands(SEED_RUNNING, RUNNING_CASES):
            if log.samples()[-1].state["t"] > duration_s - 1.5:
                break
            reply = decode_reply(c.command_raw(ROBOT, verb, payload))
            assert not reply.ok and reply.error, (verb, payload)
            sent += 1
            time.sleep(FUZZ_PAUSE_S)
        assert c.status(ROBOT)["mode"] == "running"
        summary = sim.summary()  # qbotd sim exits on the tick that finishes the run
        modes = [r.state["mode"] for r in log.samples()]
    assert sent >= RUNNING_CASES // 2, sent  # all of them unless the machine is very busy
    run = modes[modes.index("running") :]
    assert set(run) <= {"running", "finished"} and run.count("finished") <= 1, set(run)
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"])
    assert summary["duration_s"] == pytest.approx(duration_s, abs=0.02)
    print(f"{sent} malformed commands during the run")


def lab_daemon_config(directory: Path) -> Path:
    """deploy/zenoh/lab-daemon.json5 next to the daemon's config, with the example passwords."""
    directory.mkdir(parents=True, exist_ok=True)
    text = (DEPLOY_ZENOH / "lab-daemon.json5").read_text()
    credentials = DEPLOY_ZENOH / "credentials.example.txt"
    assert "/etc/qbotd/zenoh-credentials.txt" in text
    path = directory / "lab-daemon.json5"
    path.write_text(text.replace("/etc/qbotd/zenoh-credentials.txt", str(credentials)))
    return path


def refused_everything(port: int, who: str | None) -> None:
    """A viewer (who="viewer") or a session without credentials (None) cannot start or stop."""
    config = None if who is None else DEPLOY_ZENOH / f"{who}.json5"
    with client_when_up(port, config_path=config, timeout_s=1.0) as c:
        denied = AccessDeniedError if who == "viewer" else AuthenticationError
        for verb in ("start", "stop"):
            with pytest.raises(denied):
                c.command(ROBOT, verb)
        if who == "viewer":
            assert c.status(ROBOT)["mode"] in ("idle", "running")  # viewers may read
        else:
            with pytest.raises(AuthenticationError):
                c.status(ROBOT)


def test_access_control_on_the_real_daemon(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    robot_dir = tmp_path / "robot"
    zenoh_config = lab_daemon_config(robot_dir)
    config = plant_config(robot_dir, port, zenoh_config=zenoh_config, max_duration_s=60.0)
    spawn("run", "--config", str(config), name="lab")
    operator_config = DEPLOY_ZENOH / "operator.json5"
    with client_when_up(port, config_path=operator_config, timeout_s=3.0) as operator:
        wait_status(operator, lambda s: s["mode"] == "idle", 30.0)
        refused_everything(port, "viewer")
        refused_everything(port, None)
        status = operator.status(ROBOT)
        assert status["mode"] == "idle" and status["runs"] == 0
        assert status["telemetry"]["commands_received"] == 0, "nothing reached the daemon"

        reply = operator.command(ROBOT, "start")
        assert reply.ok and reply.mode == "starting", reply
        wait_status(operator, lambda s: s["mode"] == "running", 10.0)
        refused_everything(port, "viewer")
        refused_everything(port, None)
        status = operator.status(ROBOT)
        assert status["mode"] == "running" and status["telemetry"]["commands_received"] == 1

        reply = operator.command(ROBOT, "stop")
        assert reply.ok and reply.mode == "stopped", reply
        assert operator.status(ROBOT)["reason"] == "stopped by command"
