"""System-test helpers for qbotd processes: free loopback ports, configs, process groups.

Every qbotd process runs in its own session (process group), so the world simulator that
``qbotd sim`` starts is killed with it, even after the daemon itself was SIGKILLed. The
``spawn`` fixture (``tests/system/conftest.py``) starts them and checks that no member of
any group outlives the test.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest

__all__ = [
    "DEPLOY_ZENOH",
    "REPO",
    "SIM_BASE_TOML",
    "QbotdProcess",
    "Spawn",
    "endpoint_of",
    "free_port",
    "plant_config",
    "python_m",
    "sim_args",
]

REPO = Path(__file__).resolve().parents[2]
DEPLOY_ZENOH = REPO / "deploy" / "zenoh"


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def endpoint_of(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


def _group_members(pgid: int) -> list[int]:
    """Pids of live (non-zombie) processes in process group ``pgid``, from /proc."""
    members: list[int] = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (comm) "
        if fields[0] != "Z" and int(fields[2]) == pgid:
            members.append(int(entry))
    return members


class QbotdProcess:
    """``python -m qbotd ARGS`` in its own process group, stdout/stderr to files in ``cwd``."""

    def __init__(self, args: Sequence[str], *, cwd: Path, name: str) -> None:
        self.args = list(args)
        self.cwd = cwd
        self.stdout_path = cwd / f"{name}.stdout"
        self.stderr_path = cwd / f"{name}.stderr"
        with open(self.stdout_path, "wb") as out, open(self.stderr_path, "wb") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "qbotd", *self.args],
                cwd=cwd, stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                start_new_session=True,
            )  # fmt: skip
        self.pgid = self.proc.pid

    def wait(self, timeout_s: float) -> int:
        """The exit status (fails the test if the process is still running after timeout_s)."""
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(f"qbotd {' '.join(self.args)} still running after {timeout_s} s")

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def summary(self, timeout_s: float = 90.0) -> dict[str, Any]:
        """Wait for the end and parse the ``--json`` summary on stdout."""
        self.wait(timeout_s)
        text = self.stdout_path.read_text()
        try:
            value: dict[str, Any] = json.loads(text)
        except ValueError:
            pytest.fail(f"no JSON summary (status {self.proc.returncode}): {text!r}\n"
                        f"{self.stderr()[-3000:]}")  # fmt: skip
        return value

    def signal_group(self, signum: int) -> None:
        try:
            os.killpg(self.pgid, signum)
        except ProcessLookupError:
            pass

    def members(self) -> list[int]:
        return _group_members(self.pgid)

    def close(self) -> None:
        """SIGTERM, then SIGKILL the whole group; wait until nothing of it is left."""
        if self.proc.poll() is None:
            self.signal_group(signal.SIGTERM)
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                pass
        self.signal_group(signal.SIGKILL)
        if self.proc.poll() is None:
            self.proc.wait(timeout=5.0)
        deadline = time.monotonic() + 5.0
        while self.members() and time.monotonic() < deadline:
            time.sleep(0.05)


Spawn = Callable[..., QbotdProcess]


# What these tests check does not depend on the base-feedback timeout, but a shared two-core
# machine can starve the simulator or the daemon for over 100 ms (the default limit), which
# would end a run with a fault that has nothing to do with the test.
SIM_BASE_TOML = "[safety]\nfeedback_timeout_s = 0.5\n"


def sim_args(directory: Path, port: int | None, duration_s: float, *extra: str) -> list[str]:
    """``qbotd sim`` arguments: JSON summary, zenoh on the port (None: telemetry off), and a
    base config in ``directory`` with a lenient base-feedback timeout."""
    base = directory / "sim-base.toml"
    if not base.is_file():
        directory.mkdir(parents=True, exist_ok=True)
        base.write_text(SIM_BASE_TOML)
    args = ["sim", "--duration", f"{duration_s:g}", "--json", "--config", str(base)]
    args += ["--no-telemetry"] if port is None else ["--zenoh-listen", endpoint_of(port)]
    return [*args, *extra]


def plant_config(
    directory: Path,
    port: int,
    *,
    zenoh_config: Path | None = None,
    max_duration_s: float = 2.0,
    recordings: str = "runs",
    command_limit: tuple[float, int] | None = (1000.0, 1000),
) -> Path:
    """A ``qbotd run`` config on the in-process plant: idle until commanded, zenoh on ``port``.
    command_limit: [telemetry] command_rate_hz and command_burst (the fuzz tests send
    hundreds a second; None: the daemon's defaults)."""
    directory.mkdir(parents=True, exist_ok=True)
    lines = [
        'pose_source = "plant"',
        'drive_sink = "plant"',
        "[run]",
        "autostart = false",
        f"max_duration_s = {max_duration_s}",
        "[telemetry]",
        f'listen = ["{endpoint_of(port)}"]',
    ]
    if command_limit is not None:
        lines += [f"command_rate_hz = {command_limit[0]}", f"command_burst = {command_limit[1]}"]
    if zenoh_config is not None:
        lines.append(f'zenoh_config = "{zenoh_config.name}"')  # relative to the config file
    lines += ["[recording]", f'directory = "{recordings}"']
    path = directory / "qbotd.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def python_m(*args: str, timeout_s: float = 60.0, cwd: Path | None = None
             ) -> subprocess.CompletedProcess[str]:  # fmt: skip
    """``python -m ARGS`` (rerun's CLI, qbotctl, qbotd.recording) with captured output."""
    return subprocess.run(
        [sys.executable, "-m", *args], capture_output=True, text=True, timeout=timeout_s,
        check=False, cwd=cwd,
    )  # fmt: skip
