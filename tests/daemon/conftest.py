"""Helpers for daemon tests: a Daemon on the in-process plant with a virtual clock."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pytest

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.plant_driver import PlantBase, PlantPoseSource
from gains import GainTable
from qbotd.config import Config
from qbotd.control.modes import Mode
from qbotd.control.table_source import open_table
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.records import Event, TickRecord

X0 = Pose2D(0.4, 0.0, math.pi / 2)


@pytest.fixture(scope="session")
def table() -> GainTable:
    """The shipped default table."""
    return open_table("builtin:circle_r0.5_T9")


@dataclass
class Capture:
    """An Output that keeps everything."""

    ticks: list[TickRecord] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)

    def record_tick(self, rec: TickRecord) -> None:
        self.ticks.append(rec)

    def record_event(self, ev: Event) -> None:
        self.events.append(ev)

    def kinds(self) -> list[str]:
        return [e.kind for e in self.events]


class Rig:
    """A daemon, its plant, a virtual clock, and what it emitted."""

    def __init__(self, table: GainTable, *, x0: Pose2D = X0, plant: PlantParams | None = None, **config: object) -> None:
        self.now_s = 0.0
        self.dt_s = 0.01
        self.plant = DiffDrivePlant(plant or PlantParams(), pose=x0)
        self.base = PlantBase(self.plant, self.clock)
        self.pose = PlantPoseSource(self.plant, clock=self.clock)
        cfg = Config().replace(**config) if config else Config()
        self.capture = Capture()
        self.daemon = Daemon(cfg, table, self.base, self.pose, table_name="default", outputs=[self.capture])

    def clock(self) -> float:
        return self.now_s

    def mode(self) -> Mode:
        """The daemon's mode now. (A call: mypy would carry what one assertion proved about
        ``daemon.mode`` past the steps that change it.)"""
        return self.daemon.mode

    def start(
        self,
        *,
        table: GainTable | None = None,
        check_gate: bool = True,
        expected_x0: tuple[float, float, float] | None = None,
    ) -> str | None:
        """Apply a start now (Request's fields); the refusal, or None."""
        request = Request("start", table=table, check_gate=check_gate, expected_x0=expected_x0)
        return self.daemon.apply_now(request, self.now_s)

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.daemon.tick(self.now_s)
            self.plant.step(self.dt_s)
            self.now_s += self.dt_s

    def run_until_end(self, limit_s: float = 60.0) -> None:
        for _ in range(int(limit_s / self.dt_s)):
            self.step()
            if self.daemon.mode.value not in ("starting", "running"):
                return


def with_run(**changes: object) -> dict[str, object]:
    """Config changes as Config.replace keywords."""
    return {f"run__{k}": v for k, v in changes.items()}


