"""``qbotd sim``: the main job. The world simulator in its own process (mock Kobuki on a pty,
simulated Motive on loopback UDP), and the daemon against it through the real drivers.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import selectors
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from drivers.hal import Pose2D
from qbotd.config import Config, PlantSection
from qbotd.factory import StartupError

__all__ = ["WorldProcess", "sim_config", "world_arguments", "world_process"]

logger = logging.getLogger(__name__)

READY_TIMEOUT_S = 15.0


@dataclass
class WorldProcess:
    """A running ``python -m drivers.sim``: its pty link, NatNet port, and stdin for faults."""

    proc: subprocess.Popen[str]
    link: Path
    device: str
    command_port: int

    def send(self, line: str) -> None:
        """Send one fault/command line to the simulator."""
        if self.proc.stdin is not None and self.proc.poll() is None:
            self.proc.stdin.write(line.rstrip("\n") + "\n")
            self.proc.stdin.flush()


def world_arguments(
    plant: PlantSection,
    *,
    x0: Pose2D | None = None,
    speed_scale: float | None = None,
    start_delay_s: float | None = None,
    pose_noise_m: float | None = None,
) -> list[str]:
    """The world simulator's plant flags: each from its command-line value if given, else
    from the config's ``[plant]`` (so every key of that section has an effect here too)."""
    pose = x0 if x0 is not None else Pose2D(*plant.start_pose)
    return [
        # One word with '=': a pose starting with '-' would otherwise read as an option.
        f"--x0={pose.x_m!r},{pose.y_m!r},{pose.theta_rad!r}",
        f"--speed-scale={plant.forward_speed_scale if speed_scale is None else speed_scale!r}",
        f"--start-delay={plant.start_delay_s if start_delay_s is None else start_delay_s!r}",
        f"--pose-noise={plant.pose_noise_m if pose_noise_m is None else pose_noise_m!r}",
        f"--actuation-latency={plant.actuation_latency_s!r}",
        f"--seed={plant.seed}",
    ]


@contextmanager
def world_process(
    args: Sequence[str] = (), *, directory: Path | None = None
) -> Iterator[WorldProcess]:
    """Start the world simulator, wait for READY, and stop it on exit."""
    with tempfile.TemporaryDirectory(prefix="qbotd-sim-") as tmp:
        link = Path(directory or tmp) / "kobuki"
        cmd = [
            sys.executable,
            "-m",
            "drivers.sim",
            "--link",
            str(link),
            "--command-port",
            "0",
            *args,
        ]
        proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1
        )
        try:
            device, port = _await_ready(proc)
            yield WorldProcess(proc, link, device, port)
        finally:
            _terminate(proc)


def _await_ready(proc: subprocess.Popen[str]) -> tuple[str, int]:
    if proc.stdout is None:
        raise StartupError("world simulator has no stdout")
    selector = selectors.DefaultSelector()
    selector.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + READY_TIMEOUT_S
    try:
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                raise StartupError(f"world simulator exited with status {proc.returncode}")
            if not selector.select(timeout=0.2):
                continue
            line = proc.stdout.readline()
            if line.startswith("READY "):
                _, device, port = line.split()
                return device, int(port)
    finally:
        selector.close()
    raise StartupError(f"world simulator not ready within {READY_TIMEOUT_S:g} s")


def _terminate(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=3.0)
    for stream in (proc.stdin, proc.stdout):
        if stream is not None:
            try:
                stream.close()
            except OSError:
                pass


def sim_config(
    world: WorldProcess,
    *,
    base: Config | None = None,
    zenoh_listen: str | None = None,
    telemetry: bool = True,
    record: bool = True,
    duration_s: float = 0.0,
    recording_dir: str = "runs",
) -> Config:
    """The hardware-in-the-loop configuration for a running world simulator."""
    base = base or Config()
    listen = (zenoh_listen,) if zenoh_listen else base.telemetry.listen
    config = dataclasses.replace(
        base,
        pose_source="natnet",
        drive_sink="kobuki",
        base_dir=os.getcwd(),
        kobuki=dataclasses.replace(base.kobuki, port=str(world.link), connect_timeout_s=5.0),
        natnet=dataclasses.replace(
            base.natnet, server="127.0.0.1", command_port=world.command_port, data_port=0
        ),
        run=dataclasses.replace(base.run, autostart=True, max_duration_s=duration_s),
        telemetry=dataclasses.replace(base.telemetry, enabled=telemetry, listen=listen),
        recording=dataclasses.replace(base.recording, enabled=record, directory=recording_dir),
    )
    config.check()
    return config
