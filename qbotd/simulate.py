"""``qbotd simulate``: the daemon's controller against the in-process plant, faster than real time.

The same :class:`qbotd.daemon.Daemon` tick runs against a :class:`drivers.plant.DiffDrivePlant`
on a virtual clock: at each tick the pose is read, the command computed and held for one
step while the plant integrates exactly (zero-order hold, as on the robot). The thesis's
27 s default case takes well under a second.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams
from gains import GainTable
from qbotd.config import Config
from qbotd.daemon import Daemon, Request
from qbotd.hal import PlantBase, PlantPoseSource
from qbotd.modes import ACTIVE_MODES
from qbotd.summary import RunSummary

__all__ = ["SimulationResult", "simulate"]


@dataclass(frozen=True)
class SimulationResult:
    """How the run ended, why, and its summary; ``refused`` holds a start-gate refusal."""

    mode: str
    reason: str
    summary: RunSummary | None
    refused: str | None = None


class _VirtualTime:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def simulate(
    table: GainTable,
    x0: Pose2D,
    *,
    dt_s: float = 0.01,
    config: Config | None = None,
    check_gate: bool = True,
    plant_params: PlantParams | None = None,
) -> SimulationResult:
    """Run one whole trajectory from ``x0`` and return its summary."""
    config = config or Config()
    run = dataclasses.replace(
        config.run, start_on="command" if plant_params is None else config.run.start_on
    )
    config = dataclasses.replace(
        config,
        daemon=dataclasses.replace(config.daemon, rate_hz=1.0 / dt_s, busy_wait_s=0.0),
        run=run,
    )
    clock = _VirtualTime()
    plant = DiffDrivePlant(
        plant_params or PlantParams(wheel_base_m=config.run.wheel_base_m), pose=x0
    )
    base = PlantBase(plant, clock)
    source = PlantPoseSource(plant, clock=clock)
    daemon = Daemon(config, table, base, source)
    refused = daemon.apply_now(Request("start", check_gate=check_gate), clock.now_s)
    if refused is not None:
        return SimulationResult(daemon.mode.value, refused, None, refused)
    limit = int((table.duration + config.run.motion_timeout_s + 1.0) / dt_s) + 2
    for k in range(limit):
        clock.now_s = k * dt_s
        daemon.tick(clock.now_s)
        if daemon.mode not in ACTIVE_MODES:
            break
        plant.step(dt_s)
    if daemon.mode in ACTIVE_MODES:  # pragma: no cover - the table ends first
        daemon.apply_now(Request("stop"), clock.now_s)
    return SimulationResult(daemon.mode.value, daemon.reason, daemon.summary)
