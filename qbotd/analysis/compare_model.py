"""What ``qbotd compare`` simulates: the controller the run used, on the robot a model says.

The controller: the config the recording's ``run/meta`` holds (corrections, limits,
[control], rate...; qbotd.recording.runmeta), so the simulation commands as the run did.

The robot (the in-process plant):

- without ``--config``: the ideal robot the table was solved for, the model the run's
  controller assumed. A run on the in-process plant (``drive_sink = "plant"``) used its
  [plant] section, which is then kept. A ``qbotd sim`` run's [plant] describes the world
  simulator, a stand-in for the real robot the controller does not know: it is not used,
  so the comparison shows what the model misses.
- ``--config FILE``: the robot that file describes, a calibration (``qbotd calibrate
  --out``) or a robot's config. Its corrections for the run's table are read as the
  robot's measured scales (calibrate writes ``v_correction = 1 / speed_scale``: the
  simulated robot drives ``1 / v_correction`` times the commanded speed and turns
  ``1 / omega_correction`` times the commanded rate) and its ``[control]
  actuation_latency_s`` as the robot's actuation latency; where those are 1 and 0, its
  [plant] keys say. The rest of its [plant] (noise, lost frames, seed) is taken as it is.

Recordings older than ``run/meta`` hold neither the table nor the config: the table must
be given (``--table``) and the controller is the defaults' (no corrections).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Any

from gains import GainTable
from qbotd.config import Config, ConfigError, PlantSection, parse_config
from qbotd.config.corrections import correction_for

__all__ = ["SimModel", "run_config", "sim_model"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimModel:
    """The config to simulate with, and one line saying where its robot comes from."""

    config: Config
    robot: str


def run_config(meta: dict[str, Any] | None) -> Config:
    """The run's config from its metadata (the defaults where it has none); sections this
    version does not know are left out, with a warning."""
    if meta is None:
        return Config()
    sections = dict(meta.get("config") or {})
    for _ in range(len(sections) + 1):
        try:
            return parse_config(sections)
        except ConfigError as exc:
            bad = str(exc).split(".", 1)[0].split(":", 1)[0]
            if bad not in sections:
                raise ConfigError(f"the recording's run/meta: {exc}") from None
            logger.warning("the recording's [%s] is not understood here: %s", bad, exc)
            sections.pop(bad)
    return Config()  # pragma: no cover - every section dropped above


def sim_model(meta: dict[str, Any] | None, table: GainTable, table_name: str,
              given: Config | None = None) -> SimModel:  # fmt: skip
    """The run's controller on the robot the module's rules pick."""
    run = run_config(meta)
    if given is not None:
        plant, robot = _from_config(given, table, table_name)
    elif meta is not None and meta.get("drive_sink") == "plant":
        plant, robot = run.plant, "the in-process plant the run drove ([plant] of the run)"
    else:
        plant, robot = PlantSection(start_pose=run.plant.start_pose), "the ideal robot (the model)"
    return SimModel(run.replace(plant=plant, pose_source="plant", drive_sink="plant"), robot)


def _from_config(given: Config, table: GainTable, table_name: str) -> tuple[PlantSection, str]:
    v_corr, w_corr, where = correction_for(given.corrections, given.run, table, table_name)
    plant = given.plant
    changes: dict[str, Any] = {}
    if v_corr != 1.0:
        changes["forward_speed_scale"] = 1.0 / v_corr
    if w_corr != 1.0:
        changes["omega_scale"] = 1.0 / w_corr
    if given.control.actuation_latency_s > 0.0:
        changes["actuation_latency_s"] = given.control.actuation_latency_s
    plant = dataclasses.replace(plant, **changes)
    plant.check("plant")
    robot = (
        f"speed scale {plant.forward_speed_scale:.4f}, turn-rate scale {plant.omega_scale:.4f}, "
        f"actuation latency {plant.actuation_latency_s:.4f} s"
        + (f" (from {where}'s corrections and [control])" if changes else " (its [plant])")
    )
    return plant, robot
