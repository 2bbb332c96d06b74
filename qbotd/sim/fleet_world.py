"""The fleet's world: one ``python -m drivers.sim`` with a ``--robot`` per robot.

It announces ``READY <pty> <port> base=<URL> pose=<URL> ...``, one pair per robot in
order, and on stop writes each robot's true track and pickups to ``<file>-k`` in the job's
temporary directory (drivers/sim/__main__.py).
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qbotd.runtime.driver_factory import StartupError
from qbotd.sim.child import await_line, terminate
from qbotd.sim.world_job import READY_TIMEOUT_S, STOP_TIMEOUT_S
from qbotd.sim.world_truth import read_floats

__all__ = ["FleetWorld", "await_line", "fleet_world", "parse_pairs", "terminate"]


def parse_pairs(line: str) -> list[tuple[str, str]]:
    """The (base URL, pose URL) pairs of a READY line, in order."""
    words = line.split()[3:]
    bases = [w.removeprefix("base=") for w in words if w.startswith("base=")]
    poses = [w.removeprefix("pose=") for w in words if w.startswith("pose=")]
    if not bases or len(bases) != len(poses):
        raise StartupError(f"world simulator's READY line is not understood: {line!r}")
    return list(zip(bases, poses, strict=True))


@dataclass
class FleetWorld:
    """A running fleet world: its process, each robot's driver URLs, its log directory."""

    proc: subprocess.Popen[str]
    pairs: list[tuple[str, str]]
    directory: Path

    def stop(self) -> None:
        """End the world (SIGTERM: it writes every robot's logs), bounded."""
        terminate(self.proc, timeout_s=STOP_TIMEOUT_S)

    def truth_track(self, k: int) -> np.ndarray:
        """After :meth:`stop`: robot k's (1-based) true track, rows (stamp, x, y, theta)."""
        return read_floats(self.directory / f"truth-{k}.f64", 4)

    def pickups(self, k: int) -> np.ndarray:
        """After :meth:`stop`: robot k's command pickups, rows (stamp, speed, radius)."""
        return read_floats(self.directory / f"pickups-{k}.f64", 3)


@contextmanager
def fleet_world(
    starts: Sequence[tuple[float, float, float]], directory: Path, args: Sequence[str] = ()
) -> Iterator[FleetWorld]:
    """Start a world with one robot per start pose; stop it when the block ends."""
    cmd = [
        sys.executable, "-m", "drivers.sim", "--link", str(directory / "base.pty"),
        "--command-port", "0", f"--truth-log={directory / 'truth.f64'}",
        f"--pickup-log={directory / 'pickups.f64'}", *args,
        *(f"--robot={x!r},{y!r},{theta!r}" for x, y, theta in starts),
    ]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1
    )
    try:
        ready = await_line(proc, "READY ", READY_TIMEOUT_S, "world simulator")
        pairs = parse_pairs(ready)
        if len(pairs) != len(starts):
            raise StartupError(f"world simulator announced {len(pairs)} robots, not {len(starts)}")
        yield FleetWorld(proc, pairs, directory)
    finally:
        terminate(proc)
