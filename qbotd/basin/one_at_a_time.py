"""The one-at-a-time way: one start through the daemon's own tick, as ``qbotd simulate`` runs it.

The same loop as :func:`qbotd.sim.inprocess.simulate` (virtual clock, the in-process plant, the
start applied at tick 0, the plant stepped after each tick until the run ends), with an
output that keeps each tick's command and mode, so the reversing and saturated fractions
can be counted the way :mod:`qbotd.basin.batch` counts them: over the ticks in mode starting
or running (the horizon's last tick commands zero and is already "finished"). A command is
saturated when its faster wheel is at the limit (the controller scaled it there).

This is what the vectorised sweep is checked against (tests/daemon/test_basin.py), and
what ``qbotd bench``-style timings put beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.plant_driver import PlantBase
from gains import GainTable
from qbotd.config import Config
from qbotd.config.corrections import control_params
from qbotd.control.modes import ACTIVE_MODES, Mode
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.records import Event, TickRecord
from qbotd.runtime.summary import RunSummary
from qbotd.sim.inprocess import VirtualTime, simulation_setup
from qbotd.sim.plant import plant_pose_source

__all__ = ["StartOutcome", "simulate_one"]

_AT_LIMIT = 1e-9  # relative: a command this close to the wheel limit was scaled to it


@dataclass(frozen=True)
class StartOutcome:
    """One start's figures, as the sweep gives them (see qbotd.basin.batch.Outcomes)."""

    converged: bool
    settle_time_s: float | None
    reversing_fraction: float
    saturated_fraction: float
    faulted: bool
    ticks: int
    summary: RunSummary | None


class _Commands:
    """The tick records' mode and command (the loop's only output here)."""

    def __init__(self) -> None:
        self.ticks: list[tuple[str, float, float]] = []

    def record_tick(self, rec: TickRecord) -> None:
        self.ticks.append((rec.mode, rec.u[0], rec.u[1]))

    def record_event(self, ev: Event) -> None:
        del ev


def simulate_one(
    table: GainTable,
    x0: Pose2D,
    *,
    dt_s: float = 0.01,
    config: Config | None = None,
    table_name: str = "",
    plant_params: PlantParams | None = None,
) -> StartOutcome:
    """Run one start through the daemon (no start gate) and count its figures."""
    config, params = simulation_setup(config or Config(), plant_params, dt_s)
    clock = VirtualTime()
    plant = DiffDrivePlant(params, pose=x0)
    source = plant_pose_source(plant, config.plant, clock)
    commands = _Commands()
    daemon = Daemon(
        config, table, PlantBase(plant, clock), source, table_name=table_name, outputs=[commands]
    )
    daemon.apply_now(Request("start", check_gate=False), clock.now_s)
    limit = int((table.duration + config.run.motion_timeout_s + 1.0) / dt_s) + 2
    for k in range(limit):
        clock.now_s = k * dt_s
        daemon.tick(clock.now_s)
        if daemon.mode not in ACTIVE_MODES:
            break
        plant.step(dt_s)
    limits = control_params(config.corrections, config.run, table, table_name)
    driven = [(v, w) for mode, v, w in commands.ticks if mode in ("starting", "running")]
    at_limit = limits.max_wheel_speed_mps * (1.0 - _AT_LIMIT)
    half_base = 0.5 * limits.wheel_base_m
    saturated = sum(abs(v) + half_base * abs(w) >= at_limit for v, w in driven)
    reversing = sum(v < 0.0 for v, _ in driven)
    summary = daemon.summary
    settle = summary.settle_time_s if summary is not None else None
    finished = daemon.mode is Mode.FINISHED
    n = max(len(driven), 1)
    return StartOutcome(
        converged=finished and settle is not None,
        settle_time_s=settle if finished else None,
        reversing_fraction=reversing / n,
        saturated_fraction=saturated / n,
        faulted=daemon.mode is Mode.FAULT,
        ticks=len(driven),
        summary=summary,
    )


