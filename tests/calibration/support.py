"""Recordings with known answers: the daemon against the in-process plant on a virtual
clock (the plant's forward-speed scale and actuation latency are exact there), recorded by
the daemon's own recording manager to a real .rrd file."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from drivers.hal import Pose2D
from drivers.plant import DiffDrivePlant
from drivers.plant_driver import PlantBase, PlantPoseSource
from qbotd.config import Config
from qbotd.control.modes import ACTIVE_MODES
from qbotd.control.table_source import open_table
from qbotd.recording.run import RunRecordings
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.service import nominal_path
from qbotd.sim.inprocess import plant_from_config

TABLE = "builtin:circle_r0.5_T9"


class _Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def record_run(
    path: Path | None,
    config: Config,
    *,
    table: str = TABLE,
    angle_noise_rad: float = 0.0,
    dt_s: float = 0.01,
    watch: Callable[[Daemon], None] | None = None,
) -> tuple[Daemon, DiffDrivePlant, list[Pose2D]]:
    """One run of ``table`` on ``config`` (its [plant] shapes the plant), recorded to
    ``path`` (None: not recorded); returns the daemon, the plant and the true pose per tick.
    watch: called with the daemon after every tick."""
    config = dataclasses.replace(
        config, daemon=dataclasses.replace(config.daemon, rate_hz=1.0 / dt_s)
    )
    gains = open_table(table)
    clock = _Clock()
    plant = DiffDrivePlant(plant_from_config(config), pose=Pose2D(*config.plant.start_pose))
    base = PlantBase(plant, clock)
    source = PlantPoseSource(
        plant,
        noise_m=config.plant.pose_noise_m,
        noise_rad=angle_noise_rad,
        seed=config.plant.seed,
        clock=clock,
    )
    outputs = []
    recordings = None
    if path is not None:
        recordings = RunRecordings(
            directory=path.parent,
            nominal_path=lambda: nominal_path(gains),
            path=path,
            settings=dataclasses.replace(config.recording, buffer_records=1 << 16),
        )
        outputs.append(recordings)
    daemon = Daemon(config, gains, base, source, table_name=table, outputs=outputs)
    truth: list[Pose2D] = []
    try:
        assert daemon.apply_now(Request("start"), 0.0) is None
        limit = int((gains.duration + config.run.motion_timeout_s + 1.0) / dt_s)
        for k in range(limit):
            clock.now_s = k * dt_s
            daemon.tick(clock.now_s)
            truth.append(plant.state().pose)
            if watch is not None:
                watch(daemon)
            if daemon.mode not in ACTIVE_MODES:
                break
            plant.step(dt_s)
    finally:
        if recordings is not None:
            recordings.close()
    return daemon, plant, truth
