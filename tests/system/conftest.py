"""System-test helpers: real ``qbotd`` processes on free loopback ports, real zenoh sessions.

Every qbotd process runs in its own session (process group), so the world simulator that
``qbotd sim`` starts is killed with it, even after the daemon itself was SIGKILLed; the
``spawn`` fixture checks that no member of any group outlives the test.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh

from qbotd.telemetry import NoReplyError, QbotClient, TelemetryConfigError, ZenohSettings
from qbotd.telemetry.errors import NotConnectedError

REPO = Path(__file__).resolve().parents[2]
DEPLOY_ZENOH = REPO / "deploy" / "zenoh"
ROBOT = "qbot"
STATE_KEY = f"qbot/{ROBOT}/state"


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


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Spawn]:
    """Start qbotd processes (cwd: tmp_path); all are killed, with their children, at the end."""
    started: list[QbotdProcess] = []

    def start(*args: str, name: str = "qbotd", cwd: Path | None = None) -> QbotdProcess:
        where = cwd or tmp_path
        where.mkdir(parents=True, exist_ok=True)
        proc = QbotdProcess(args, cwd=where, name=f"{name}-{len(started)}")
        started.append(proc)
        return proc

    yield start
    for proc in started:
        proc.close()
    left = {p.pgid: p.members() for p in started if p.members()}
    assert not left, f"processes left behind: {left}"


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


def session_config(port: int, *, config_path: Path | None = None) -> zenoh.Config:
    """A peer session that connects to 127.0.0.1:port (retrying every 50 ms), listens nowhere."""
    if config_path is not None:
        config = zenoh.Config.from_file(str(config_path))
    else:
        config = zenoh.Config.from_json5(json.dumps({
            "mode": "peer",
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        }))  # fmt: skip
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", json.dumps([endpoint_of(port)]))
    retry = {"period_init_ms": 50, "period_max_ms": 100, "period_increase_factor": 1.0}
    config.insert_json5("connect/retry", json.dumps(retry))
    return config


def client(port: int, *, config_path: Path | None = None, timeout_s: float = 3.0) -> QbotClient:
    """A QbotClient (qbotctl's library) on the daemon's endpoint."""
    settings = ZenohSettings(connect=(endpoint_of(port),), config_path=config_path)
    return QbotClient(settings=settings, timeout_s=timeout_s)


def client_when_up(
    port: int, *, config_path: Path | None = None, timeout_s: float = 3.0, wait_s: float = 30.0
) -> QbotClient:
    """A client-mode QbotClient (which fails to open while nobody listens), retried until up."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return client(port, config_path=config_path, timeout_s=timeout_s)
        except (TelemetryConfigError, NotConnectedError):
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.2)


def wait_status(
    c: QbotClient, predicate: Callable[[dict[str, Any]], bool], timeout_s: float
) -> dict[str, Any]:
    """Poll the status until ``predicate`` holds (bounded); the last status."""
    deadline = time.monotonic() + timeout_s
    status: dict[str, Any] = {}
    while time.monotonic() < deadline:
        try:
            status = c.status(ROBOT)
        except NoReplyError:
            status = {}
        if status and predicate(status):
            return status
        time.sleep(0.1)
    pytest.fail(f"status never matched within {timeout_s} s; last: {status}")


@dataclass(frozen=True)
class Received:
    """One state sample as the subscriber got it: local receive time and the decoded map."""

    received_s: float
    state: dict[str, Any]


class StateLog:
    """Its own zenoh session subscribed to the robot's state; optionally a slow callback."""

    def __init__(self, port: int, *, sleep_s: float = 0.0) -> None:
        self._lock = threading.Lock()
        self._samples: list[Received] = []
        self._sleep_s = sleep_s
        self.bad = 0
        self.session = zenoh.open(session_config(port))
        self._sub = self.session.declare_subscriber(STATE_KEY, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        now = time.monotonic()
        try:
            state = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
        except (ValueError, msgpack.UnpackException):
            self.bad += 1
            return
        with self._lock:
            self._samples.append(Received(now, state))
        if self._sleep_s:
            time.sleep(self._sleep_s)

    def samples(self) -> list[Received]:
        with self._lock:
            return list(self._samples)

    def wait_for(self, predicate: Callable[[dict[str, Any]], bool], timeout_s: float) -> Received:
        """The first sample (from now on, bounded wait) whose state satisfies ``predicate``."""
        deadline = time.monotonic() + timeout_s
        seen = 0
        while time.monotonic() < deadline:
            samples = self.samples()
            for r in samples[seen:]:
                if predicate(r.state):
                    return r
            seen = len(samples)
            time.sleep(0.02)
        last = self.samples()[-1:] or None
        pytest.fail(f"no matching state sample within {timeout_s} s; last: {last}")

    def close(self) -> None:
        self._sub.undeclare()  # type: ignore[no-untyped-call]
        self.session.close()  # type: ignore[no-untyped-call]

    def __enter__(self) -> StateLog:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def finite3(value: object) -> bool:
    return (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(v, float) and math.isfinite(v) for v in value)
    )


def python_m(*args: str, timeout_s: float = 60.0, cwd: Path | None = None
             ) -> subprocess.CompletedProcess[str]:  # fmt: skip
    """``python -m ARGS`` (rerun's CLI, qbotctl, qbotd.recording) with captured output."""
    return subprocess.run(
        [sys.executable, "-m", *args], capture_output=True, text=True, timeout=timeout_s,
        check=False, cwd=cwd,
    )  # fmt: skip
