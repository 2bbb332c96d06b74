"""``qbotd sim``: the main job. The world simulator in its own process (simulated base on a pty,
simulated Motive on loopback UDP), and the daemon against it through the real drivers.

The world writes its true track and the firmware's command pickups into the job's
temporary directory when it stops (:meth:`WorldProcess.stop`), for qbotd.sim.world_truth.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qbotd.config import Config, DriversSection
from qbotd.runtime.driver_factory import StartupError
from qbotd.sim.child import await_line, terminate
from qbotd.sim.world_truth import read_floats

__all__ = ["WorldProcess", "sim_config", "world_process"]

logger = logging.getLogger(__name__)

READY_TIMEOUT_S = 15.0
# The world joins its threads (2 s each at most) and writes its logs before it exits.
STOP_TIMEOUT_S = 10.0


@dataclass
class WorldProcess:
    """A running ``python -m drivers.sim``: its pty link, NatNet port, the driver URLs it
    announced (the daemon's ``[drivers] base`` and ``pose``), stdin for faults, and where it
    writes its truth and pickup logs on exit."""

    proc: subprocess.Popen[str]
    link: Path
    device: str
    command_port: int
    base_url: str
    pose_url: str
    truth_path: Path | None = None
    pickup_path: Path | None = None

    def stop(self) -> None:
        """End the simulator (SIGTERM: it writes its logs), waiting a bounded time."""
        terminate(self.proc, timeout_s=STOP_TIMEOUT_S)

    def truth_track(self) -> np.ndarray:
        """After :meth:`stop`: the true track, rows (stamp_s, x_m, y_m, theta_rad)."""
        return read_floats(self.truth_path, 4) if self.truth_path else np.empty((0, 4))

    def pickups(self) -> np.ndarray:
        """After :meth:`stop`: the firmware's command pickups, rows (stamp_s, speed, radius)."""
        return read_floats(self.pickup_path, 3) if self.pickup_path else np.empty((0, 3))

    def send(self, line: str) -> None:
        """Send one fault/command line to the simulator."""
        if self.proc.stdin is not None and self.proc.poll() is None:
            self.proc.stdin.write(line.rstrip("\n") + "\n")
            self.proc.stdin.flush()


@contextmanager
def world_process(
    args: Sequence[str] = (), *, directory: Path | None = None
) -> Iterator[WorldProcess]:
    """Start the world simulator, wait for READY, and stop it on exit."""
    with tempfile.TemporaryDirectory(prefix="qbotd-sim-") as tmp:
        link = Path(directory or tmp) / "base.pty"
        truth, pickups = Path(tmp) / "truth.f64", Path(tmp) / "pickups.f64"
        cmd = [
            sys.executable,
            "-m",
            "drivers.sim",
            "--link",
            str(link),
            "--command-port",
            "0",
            f"--truth-log={truth}",
            f"--pickup-log={pickups}",
            *args,
        ]
        proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1
        )
        try:
            ready = _await_ready(proc)
            yield WorldProcess(proc, link, ready.device, ready.command_port, ready.base_url,
                               ready.pose_url, truth, pickups)  # fmt: skip
        finally:
            terminate(proc)


@dataclass(frozen=True)
class _Ready:
    """The world simulator's READY line: ``READY <pty> <port> base=<URL> pose=<URL>``."""

    device: str
    command_port: int
    base_url: str
    pose_url: str

    @classmethod
    def parse(cls, line: str) -> _Ready:
        words = line.split()
        urls = dict(w.split("=", 1) for w in words[3:] if "=" in w)
        if len(words) < 3 or not {"base", "pose"} <= urls.keys():
            raise StartupError(f"world simulator's READY line is not understood: {line!r}")
        return cls(words[1], int(words[2]), urls["base"], urls["pose"])


def _await_ready(proc: subprocess.Popen[str]) -> _Ready:
    return _Ready.parse(await_line(proc, "READY ", READY_TIMEOUT_S, "world simulator"))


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
        drivers=DriversSection.of(base=world.base_url, pose=world.pose_url),
        base_dir=os.getcwd(),
        run=dataclasses.replace(base.run, autostart=True, max_duration_s=duration_s),
        telemetry=dataclasses.replace(base.telemetry, enabled=telemetry, listen=listen),
        recording=dataclasses.replace(base.recording, enabled=record, directory=recording_dir),
    )
    config.check()
    return config
