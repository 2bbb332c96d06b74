"""The main job measured from outside: ``qbotd sim`` as its own processes, watched through /proc.

``SimJob.measure`` starts ``qbotd sim`` (daemon plus its world simulator child) on a free
loopback port with a recording, lets it settle into steady state, then measures in turn:
CPU per process and per named thread, state telemetry latency beside a plain zenoh
publisher (``qbotd.telemetry.bench.state_latency``), and optionally the loop under a command
flood (``qbotd.telemetry.flood``, its window fitted into what the run has left). At the
end it reads the run summary and the recording's size.
"""

from __future__ import annotations

import json
import logging
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path
from typing import IO, Any, Final

from qbotd.bench import proccpu

logger = logging.getLogger(__name__)

__all__ = ["BenchJobError", "SimJob", "free_port", "job_duration_s", "log_tail"]

WARM_UP_S: Final = 4.0
_RATE_HZ: Final = 100.0  # qbotd sim's default loop rate
_WORLD_WAIT_S: Final = 10.0
_WORLD_ARGV: Final = b"\0drivers.sim\0"  # how qbotd sim starts its world: python -m drivers.sim
_PACER_ARGV: Final = b"\0drivers.kobuki.pacer\0"  # and the world its firmware's pacer
# After the windows: the phases' own set-up (the latency phase's publisher process and
# sessions take 2 s or more) and the flood's status after it. With the default windows the
# job is then the default table's whole horizon.
_TAIL_S: Final = 3.0
MAX_JOB_S: Final = 27.0  # the default table's horizon
LOG_TAIL_LINES: Final = 8


class BenchJobError(ValueError):
    """The measurement windows do not fit in one run of the default table."""


def job_duration_s(cpu_s: float, latency_s: float, flood_s: float) -> float:
    """Trajectory time the job needs: warm-up, the windows, a tail; at most the table's."""
    for name, value in (("CPU", cpu_s), ("latency", latency_s), ("flood", flood_s)):
        if not 0.0 <= value <= MAX_JOB_S:
            raise BenchJobError(f"the {name} window must be in [0, {MAX_JOB_S:g}] s")
    if cpu_s <= 0.0:
        raise BenchJobError("the CPU window must be positive")
    needed_s = WARM_UP_S + cpu_s + latency_s + flood_s + _TAIL_S
    if needed_s > MAX_JOB_S:
        raise BenchJobError(
            f"warm-up {WARM_UP_S:g} s + windows + {_TAIL_S:g} s = {needed_s:g} s is longer "
            f"than one run ({MAX_JOB_S:g} s): shorten --cpu/--latency/--flood-seconds"
        )
    return needed_s


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@dataclass
class SimJob:
    """One ``qbotd sim`` run to be measured (recording at ``record``, zenoh on ``port``;
    ``config``: its ``--config``, which must keep the robot's id and keys)."""

    record: Path
    port: int
    duration_s: float = 27.0
    robot_id: str = "qbot"
    config: Path | None = None

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    def _start(self, log: IO[bytes]) -> subprocess.Popen[bytes]:
        argv = [
            sys.executable,
            "-m",
            "qbotd",
            "sim",
            "--duration",
            str(self.duration_s),
            "--json",
            "--zenoh-listen",
            self.endpoint,
            "--record",
            str(self.record),
            *(["--config", str(self.config)] if self.config is not None else []),
        ]
        # The log goes to a file: a pipe nobody reads until the end could fill and stall it.
        return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=log)

    def measure(
        self,
        *,
        cpu_s: float,
        latency_s: float,
        flood_s: float,
        progress: Callable[[str], None],
    ) -> dict[str, Any]:
        """Run the job once and measure it; the figures as a plain dict."""
        from qbotd.telemetry.bench import command_flood, state_latency

        out: dict[str, Any] = {}
        log = self.record.with_suffix(".log").open("w+b")
        proc = self._start(log)
        try:
            world = _wait_for_child(proc.pid, _WORLD_ARGV, _WORLD_WAIT_S)
            if world is None:
                progress("the world simulator did not appear: only the daemon's CPU is measured")
            time.sleep(WARM_UP_S)
            pids = {"daemon": proc.pid, **({"world": world} if world else {})}
            pacer = _wait_for_child(world, _PACER_ARGV, 1.0) if world else None
            if pacer is not None:  # the firmware's standby pacer: part of the job
                pids["standby"] = pacer
            progress(f"CPU over {cpu_s:g} s")
            first = proccpu.take(pids)
            time.sleep(cpu_s)
            cpu = proccpu.between(first, proccpu.take(pids))
            out["cpu"] = [_cpu_dict(p) for p in cpu]
            out["job_cores"] = sum(p.cores for p in cpu)
            out["job_wakes_hz"] = sum(p.wakes_hz for p in cpu)
            # A phase that fails (beside CPU hogs the run can end before the flood's last
            # status) says so in its own section; the CPU figures above are kept.
            if latency_s > 0.0:
                progress(f"state latency over {latency_s:g} s, beside a plain publisher")
                out["latency"] = _phase(lambda: state_latency(self.endpoint, self.robot_id,
                                                              latency_s))  # fmt: skip
            if flood_s > 0.0:
                progress(f"command flood over {flood_s:g} s")
                # fitted into what the run has left: on a starved machine the phases
                # before it overrun their windows, and the status after it must still come
                out["flood"] = _phase(lambda: command_flood(self.endpoint, self.robot_id,
                                                            1000.0, flood_s,
                                                            end_t_s=self.duration_s))  # fmt: skip
            stdout, _ = proc.communicate(timeout=self.duration_s + 30.0)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            log.seek(0)
            stderr = log.read()
            log.close()
        out["summary"] = _summary(stdout, stderr)
        if out["summary"].get("mode") != "finished":  # a fault: what the job said of it
            out["log_tail"] = log_tail(stderr)
        size = self.record.stat().st_size if self.record.exists() else 0
        ticks = float(out["summary"].get("duration_s") or self.duration_s) * _RATE_HZ
        out["recording_bytes"] = size
        out["recording_bytes_per_tick"] = size / ticks if ticks else None
        return out


def _phase(measure: Callable[[], Any]) -> Any:
    """``measure()`` (a dataclass as a plain dict), or what stopped it as ``{"error": ...}``."""
    try:
        value = measure()
        return asdict(value) if is_dataclass(value) and not isinstance(value, type) else value
    except (OSError, TimeoutError, RuntimeError, ValueError) as exc:
        logger.warning("bench phase failed: %s", exc)
        return {"error": f"{type(exc).__name__}: {exc}"}


def _wait_for_child(pid: int, argv: bytes, timeout_s: float) -> int | None:
    """The child of ``pid`` whose command line holds ``argv``, once it is there. Another
    child may come first and go (a library probing the system), so match the command line."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for child in proccpu.children_of(pid):
            if argv in proccpu.cmdline(child):
                return child
        time.sleep(0.05)
    return None


def _ran(t: proccpu.ThreadCpu) -> bool:
    """A thread that ran in the window: by its CPU, or by its wakes, since a short window's
    CPU counts whole clock ticks (10 ms: 0.005 core over 2 s), which a thread that wakes
    ten times a second for a few hundred microseconds can miss."""
    return t.cores >= 0.001 or t.wakes_hz >= 1.0


def _cpu_dict(p: proccpu.ProcessCpu) -> dict[str, Any]:
    ran = [t for t in p.threads if _ran(t)]
    return {
        "process": p.label,
        "cores": p.cores,
        "threads": {t.name: t.cores for t in ran},
        "wakes_hz": p.wakes_hz,
        "thread_wakes_hz": {t.name: t.wakes_hz for t in ran},
    }


def log_tail(stderr: bytes, lines: int = LOG_TAIL_LINES) -> list[str]:
    """The job's last log lines (the world's warning of its base's gaps comes at its exit)."""
    return stderr.decode(errors="replace").strip().splitlines()[-lines:]


def _summary(stdout: bytes, stderr: bytes) -> dict[str, Any]:
    try:
        value = json.loads(stdout.decode().strip().splitlines()[-1])
    except (ValueError, IndexError):
        tail = stderr.decode(errors="replace").strip().splitlines()[-3:]
        return {"error": "qbotd sim printed no summary: " + " | ".join(tail)}
    return value if isinstance(value, dict) else {"error": "summary is not an object"}
