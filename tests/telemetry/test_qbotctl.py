"""qbotctl as a subprocess against the real daemon on the plant over a real zenoh session."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.telemetry.live import TABLE, LiveDaemon


def qbotctl(*args: str, timeout_s: float = 30) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "qbotd.cli.qbotctl", *args],
        capture_output=True, text=True, timeout=timeout_s,
    )  # fmt: skip


def test_list_status_commands_watch(daemon: LiveDaemon) -> None:
    c = ["--connect", daemon.endpoint, "--json"]
    done = qbotctl(*c, "list")
    assert done.returncode == 0 and json.loads(done.stdout) == {"robots": ["qbot"]}
    status = json.loads(qbotctl(*c, "status").stdout)
    assert status["mode"] == "idle" and status["robot"] == "qbot" and status["table"] == TABLE

    refused = qbotctl(*c, "start", "--x0", "1.4,1,0")
    assert refused.returncode == 1 and "from the expected x0" in json.loads(refused.stdout)["error"]
    assert qbotctl(*c, "load", TABLE).returncode == 0
    started = qbotctl(*c, "start", "--x0", "0.4,0,1.57")
    assert started.returncode == 0, started
    assert json.loads(started.stdout)["mode"] in ("starting", "running")
    daemon.wait_mode("running")

    watched = qbotctl(*c, "watch", "--count", "3", "--interval-ms", "50")
    text = qbotctl("--connect", daemon.endpoint, "watch", "--count", "2")
    rows = [json.loads(line) for line in watched.stdout.splitlines()]
    assert watched.returncode == 0 and len(rows) == 3
    assert set(rows[0]) == {"seq", "t", "pose", "error", "u", "mode"}
    assert rows[0]["mode"] == "running" and rows[0]["seq"] < rows[2]["seq"]
    assert text.returncode == 0 and "pose=(" in text.stdout and "err=(" in text.stdout
    assert qbotctl(*c, "stop").returncode == 0 and daemon.mode == "stopped"


def test_no_daemon_is_exit_1_without_traceback(port: int) -> None:
    for args in (["list"], ["status"], ["stop"], ["watch", "--count", "1"]):
        done = qbotctl("--connect", f"tcp/127.0.0.1:{port}", "--timeout", "0.5", *args)
        assert done.returncode == 1, (args, done)
        assert "Traceback" not in done.stderr


def test_bad_arguments_are_exit_2() -> None:
    bad = [["--connect", "bogus", "status"], ["start", "--x0", "1,2"], ["fly"],
           ["--timeout", "-1", "list"], ["--config", "/nonexistent.json5", "list"]]  # fmt: skip
    for args in bad:
        done = qbotctl(*args)
        assert done.returncode == 2, (args, done.stderr)
        assert "Traceback" not in done.stderr
    assert qbotctl("--help").returncode == 0
