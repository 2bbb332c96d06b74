"""qbotctl against a real running ``qbotd sim``: list, status, watch, stop; no daemon: exit 1."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from qbotd.recording import verify_rrd
from tests.system.conftest import Spawn, StateLog, endpoint_of, free_port, sim_args

pytestmark = pytest.mark.system

_SCRIPT = Path(sys.executable).with_name("qbotctl")
QBOTCTL = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "qbotd.cli.qbotctl"]


def qbotctl(port: int, *args: str, timeout_s: float = 30.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*QBOTCTL, "--connect", endpoint_of(port), *args],
        capture_output=True, text=True, timeout=timeout_s, check=False,
    )  # fmt: skip


@pytest.mark.timing  # state rate / run duration on a shared machine
def test_qbotctl_lists_shows_watches_and_stops_a_running_sim(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    path = tmp_path / "stopped.rrd"
    sim = spawn(*sim_args(tmp_path, port, 60.0, "--record", str(path)), name="sim")
    with StateLog(port) as log:
        log.wait_for(lambda s: s["mode"] == "running", 40.0)

        listed = qbotctl(port, "list")
        assert listed.returncode == 0 and listed.stdout.split() == ["qbot"], listed

        status = qbotctl(port, "--json", "status")
        assert status.returncode == 0, status.stderr
        body = json.loads(status.stdout)
        assert body["robot"] == "qbot" and body["mode"] == "running"
        assert body["loop"]["rate_hz"] == pytest.approx(100.0, rel=0.05)
        assert body["table"] == "builtin:circle_r0.5_T9"
        human = qbotctl(port, "status")
        assert human.returncode == 0 and "robot qbot: mode running" in human.stdout

        watched = qbotctl(port, "--json", "watch", "--count", "3", "--interval-ms", "100")
        assert watched.returncode == 0, watched.stderr
        rows = [json.loads(line) for line in watched.stdout.splitlines()]
        assert len(rows) == 3 and all(r["mode"] == "running" for r in rows)
        assert rows[0]["seq"] < rows[1]["seq"] < rows[2]["seq"]

        stopped = qbotctl(port, "stop")
        assert stopped.returncode == 0 and "stop: ok (mode stopped)" in stopped.stdout, stopped
        log.wait_for(lambda s: s["mode"] == "stopped", 5.0)
    summary = sim.summary()
    assert summary["mode"] == "stopped" and summary["reason"] == "stopped by command"
    assert sim.proc.returncode == 1  # qbotd sim: a run that did not finish
    ok, message = verify_rrd(path)  # a stopped run leaves a complete recording
    assert ok, message


@pytest.mark.parametrize("command", [["list"], ["status"], ["stop"], ["--json", "status"]])
def test_qbotctl_without_a_daemon_fails_cleanly(command: list[str]) -> None:
    done = qbotctl(free_port(), "--timeout", "0.5", *command)
    assert done.returncode == 1, done
    assert "Traceback" not in done.stderr
    message = done.stdout + done.stderr
    assert "qbotctl: error: nothing answers at tcp/127.0.0.1:" in message, message
