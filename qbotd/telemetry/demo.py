"""A stand-in daemon for trying qbotctl and for tests: a toy robot driving a circle on zenoh.

    python -m qbotd.telemetry.cli_demo [--listen tcp/127.0.0.1:7447] [--rate 100] [--seconds S]

It is not the controller: poses are the nominal circle plus a decaying error.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from pathlib import Path

from qbotd.runtime.records import TickRecord
from qbotd.telemetry.commands import (
    Command,
    CommandReply,
    LoadCommand,
    StartCommand,
    StopCommand,
)
from qbotd.telemetry.schema import Status

__all__ = ["ToyRobot", "make_tick"]

logger = logging.getLogger(__name__)

RADIUS_M = 0.5
PERIOD_S = 9.0


class ToyRobot:
    """A CommandHandler with the daemon's modes: idle -> (load) -> ready -> (start) -> running
    -> (stop) -> stopped. Refuses what the real daemon would refuse; records every command."""

    def __init__(self, *, pose: tuple[float, float, float] = (0.4, 0.0, math.pi / 2)) -> None:
        self.mode = "idle"
        self.table: str | None = None
        self.pose = pose
        self.commands: list[Command] = []
        self._lock = threading.Lock()

    def handle(self, command: Command) -> CommandReply:
        with self._lock:
            self.commands.append(command)
            match command:
                case LoadCommand(table=table):
                    if self.mode == "running":
                        reason = "cannot load a table while running"
                        return CommandReply.refused(reason, mode=self.mode)
                    if not Path(table).is_file():
                        return CommandReply.refused(f"no gain table at {table}", mode=self.mode)
                    self.table, self.mode = table, "ready"
                case StartCommand(table=table, x0=x0, check_x0=check_x0):
                    if self.mode == "running":
                        return CommandReply.refused("already running", mode=self.mode)
                    if table is not None:
                        if not Path(table).is_file():
                            return CommandReply.refused(f"no gain table at {table}", mode=self.mode)
                        self.table = table
                    if self.table is None:
                        return CommandReply.refused("no gain table loaded", mode=self.mode)
                    if check_x0 and x0 is not None and math.dist(x0[:2], self.pose[:2]) > 0.2:
                        return CommandReply.refused(
                            "measured pose is more than 0.2 m from x0", mode=self.mode
                        )
                    self.mode = "running"
                case StopCommand():
                    if self.mode == "running":
                        self.mode = "stopped"
            return CommandReply(ok=True, mode=self.mode)

    def status(self) -> Status:
        with self._lock:
            return Status(
                mode=self.mode,
                pose_age_s=0.004,
                table=self.table,
                loop={"rate_hz": 100.0, "lateness_p99_s": 0.0005, "overruns": 0},
                drivers={"base": "ok (toy)", "pose": "ok (toy)"},
            )


def make_tick(seq: int, *, dt_s: float = 0.01, mode: str = "running") -> TickRecord:
    """The tick ``seq`` of a toy run on the thesis circle (r = 0.5 m, T = 9 s)."""
    t = seq * dt_s
    w = 2 * math.pi / PERIOD_S
    nominal = (RADIUS_M * math.cos(w * t), RADIUS_M * math.sin(w * t), math.pi / 2 + w * t)
    decay = math.exp(-t)
    error = (-0.1 * decay, 0.02 * decay, 0.05 * decay)
    return TickRecord(
        seq=seq,
        t_s=t,
        stamp_s=time.monotonic(),
        pose=(nominal[0] + error[0], nominal[1] + error[1], nominal[2] + error[2]),
        nominal=nominal,
        error=error,
        u=(RADIUS_M * w, w),
        mode=mode,
        gains=(1.0, 0.0, 0.0, 0.0, 1.0, 1.2),
        pose_age_s=0.004,
        lateness_s=0.0002,
        compute_s=0.0003,
    )
