"""``qbotd simulate``: the daemon's controller against the in-process plant, faster than real time.

The same :class:`qbotd.runtime.daemon.Daemon` tick runs against a
:class:`drivers.plant.DiffDrivePlant` on a virtual clock: at each tick the pose is read, the
command computed and held for one
step while the plant integrates exactly (zero-order hold, as on the robot). The thesis's
27 s default case takes well under a second.

The config's ``[plant]`` section is applied (qbotd.sim.plant): forward-speed and turn-rate
scale, actuation latency and start delay shape the plant; pose and angle noise, lost
frames and seed the pose source; start pose is where the run starts unless an ``x0`` is
given (only ``bump_period_s`` is the world simulator's alone). The run is also judged on
the plant's true pose (qbotd.sim.truth): its state at every tick, before the command acts.
The control period is bounded (``MIN_DT_S`` .. ``MAX_DT_S``): no faster than the
daemon's own loop can run (its ``daemon.rate_hz`` is at most 1000), no slower than 0.1 s
(five Kobuki feedback periods, ten times the robot's 10 ms), beyond which the held
command is no longer the continuous-time law the table was solved for.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.plant_driver import PlantBase
from gains import GainTable
from qbotd.config import Config, ConfigError
from qbotd.control.modes import ACTIVE_MODES, Mode
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.summary import RunSummary
from qbotd.sim.plant import plant_from_config, plant_pose_source
from qbotd.sim.pose_delay import DelayedPoseSource
from qbotd.sim.truth import TruthSummary, truth_summary

__all__ = [
    "MAX_DT_S", "MIN_DT_S", "SimulationResult", "plant_from_config", "simulate",
    "simulation_setup",
]  # fmt: skip

MIN_DT_S = 1e-3
MAX_DT_S = 0.1


@dataclass(frozen=True)
class SimulationResult:
    """How the run ended, why, and its summary; ``refused`` holds a start-gate refusal;
    ``truth`` the run judged on the plant's true pose."""

    mode: str
    reason: str
    summary: RunSummary | None
    refused: str | None = None
    truth: TruthSummary | None = None


class VirtualTime:
    """The simulation's clock: whatever time the loop last set (``now_s``)."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def simulation_setup(
    config: Config, plant_params: PlantParams | None, dt_s: float
) -> tuple[Config, PlantParams]:
    """The config a simulated run ticks with (the loop at ``dt_s``, no busy-wait; trajectory
    time from the start command when the plant obeys at once, else from motion) and the
    plant's parameters (``plant_params``, else the config's ``[plant]``)."""
    params = plant_params or plant_from_config(config)
    prompt = params.start_delay_s == 0.0 and params.actuation_latency_s == 0.0
    run = dataclasses.replace(config.run, start_on="command" if prompt else config.run.start_on)
    config = dataclasses.replace(
        config,
        daemon=dataclasses.replace(config.daemon, rate_hz=1.0 / dt_s, busy_wait_s=0.0),
        run=run,
    )
    return config, params


def simulate(
    table: GainTable,
    x0: Pose2D | None = None,
    *,
    dt_s: float = 0.01,
    config: Config | None = None,
    check_gate: bool = True,
    plant_params: PlantParams | None = None,
    outputs: Sequence[Any] = (),
    pose_latency_s: float = 0.0,
) -> SimulationResult:
    """Run one whole trajectory from ``x0`` (default ``plant.start_pose``); return its summary.

    plant_params overrides the plant ``config.plant`` describes; outputs get every tick and
    event as the service's do (qbotd compare keeps the simulated track); pose_latency_s:
    each pose reaches the daemon that late (qbotd.sim.pose_delay). Trajectory time
    starts on the start command when the plant moves as soon as it is commanded (no start
    delay, no latency: motion and command coincide), else as ``run.start_on`` says.
    """
    if not MIN_DT_S <= dt_s <= MAX_DT_S:
        raise ConfigError(f"dt: must be in [{MIN_DT_S:g}, {MAX_DT_S:g}] s, got {dt_s:g}")
    config, params = simulation_setup(config or Config(), plant_params, dt_s)
    clock = VirtualTime()
    start = x0 if x0 is not None else Pose2D(*config.plant.start_pose)
    plant = DiffDrivePlant(params, pose=start)
    base = PlantBase(plant, clock)
    source: Any = plant_pose_source(plant, config.plant, clock)
    if pose_latency_s > 0.0:
        source = DelayedPoseSource(source, pose_latency_s, clock)
    daemon = Daemon(config, table, base, source)
    daemon.outputs = list(outputs)
    refused = daemon.apply_now(Request("start", check_gate=check_gate), clock.now_s)
    if refused is not None:
        return SimulationResult(daemon.mode.value, refused, None, refused)
    limit = int((table.duration + config.run.motion_timeout_s + 1.0) / dt_s) + 2
    track = np.full((limit, 4), np.nan)  # tick time, true pose: the run's truth
    t0_s = None
    k = 0
    for k in range(limit):
        clock.now_s = k * dt_s
        pose = plant.state().pose
        track[k] = (clock.now_s, pose.x_m, pose.y_m, pose.theta_rad)
        daemon.tick(clock.now_s)
        if t0_s is None and daemon.mode is Mode.RUNNING:
            t0_s = clock.now_s  # the tick that began the run is trajectory time 0
        if daemon.mode not in ACTIVE_MODES:
            break
        plant.step(dt_s)
    if daemon.mode in ACTIVE_MODES:  # pragma: no cover - the table ends first
        daemon.apply_now(Request("stop"), clock.now_s)
    truth = None
    if t0_s is not None:
        rows = track[round(t0_s / dt_s) : k + 1]
        t_s = np.minimum(rows[:, 0] - t0_s, table.duration)
        profile = table.reference.profile(t_s)
        nominal = np.stack([profile.x_m, profile.y_m, profile.theta_rad], axis=1)
        truth = dataclasses.replace(
            truth_summary(t_s, rows[:, 1:], nominal, finished=daemon.mode is Mode.FINISHED),
            effective_actuation_latency_s=params.actuation_latency_s,
        )
    return SimulationResult(daemon.mode.value, daemon.reason, daemon.summary, truth=truth)
