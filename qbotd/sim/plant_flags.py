"""The plant-imperfection flags of ``qbotd sim`` and ``qbotd simulate``, one table for both.

Every flag has a ``[plant]`` key (qbotd.config.drivers.PlantSection) and wins over it; the
world simulator (``python -m drivers.sim``) takes the same flags, so ``qbotd sim`` hands
it the merged section word for word. ``--bump-period`` exists only where the world
simulator runs the plant (``qbotd sim``): the in-process plant has no floor.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from drivers import cliargs
from drivers.hal import Pose2D
from qbotd.config import PlantSection
from qbotd.config.drivers import check_section

__all__ = ["PLANT_FLAGS", "PlantFlag", "add_plant_flags", "plant_from_args", "world_arguments"]


@dataclass(frozen=True)
class PlantFlag:
    """One imperfection: its flag, its [plant] key, its argparse type, its help."""

    flag: str
    key: str
    kind: Callable[[str], float]
    metavar: str
    help: str
    in_process: bool = True  # does ``qbotd simulate`` model it

    @property
    def dest(self) -> str:
        """The argparse attribute."""
        return self.flag.removeprefix("--").replace("-", "_")


PLANT_FLAGS = (
    PlantFlag("--speed-scale", "forward_speed_scale", cliargs.positive, "K",
              "the robot drives K times the commanded forward speed (the thesis's robot drove "
              "wider circles, which its 0.83 correction shrinks: K = 1/0.83 = 1.2)"),
    PlantFlag("--omega-scale", "omega_scale", cliargs.positive, "K",
              "the robot turns K times the commanded rate"),
    PlantFlag("--kobuki-latency", "actuation_latency_s", cliargs.non_negative, "S",
              "actuation latency, s"),
    PlantFlag("--pose-noise", "pose_noise_m", cliargs.non_negative, "M",
              "mocap position noise (standard deviation), m"),
    PlantFlag("--angle-noise", "angle_noise_rad", cliargs.non_negative, "RAD",
              "mocap heading noise (standard deviation), rad"),
    PlantFlag("--drop", "drop_fraction", cliargs.probability, "FRACTION",
              "fraction of mocap frames lost, in [0, 1)"),
    PlantFlag("--start-delay", "start_delay_s", cliargs.non_negative, "S",
              "the base starts moving S late"),
    PlantFlag("--bump-period", "bump_period_s", cliargs.non_negative, "S",
              "a floor bump every S (0: none)", in_process=False),
)  # fmt: skip


def add_plant_flags(parser: argparse.ArgumentParser, *, world: bool) -> None:
    """Add the flags (``world``: with those only the world simulator models)."""
    group = parser.add_argument_group(
        "plant imperfections (SI units; each defaults to its [plant] key of --config, else none)"
    )
    for f in PLANT_FLAGS:
        if world or f.in_process:
            group.add_argument(
                f.flag, type=f.kind, metavar=f.metavar, help=f"{f.help} (plant.{f.key})"
            )


def plant_from_args(plant: PlantSection, args: argparse.Namespace) -> PlantSection:
    """The config's ``[plant]`` with every flag given on the command line in its place,
    checked (a ConfigError names the key)."""
    given = {f.key: v for f in PLANT_FLAGS if (v := getattr(args, f.dest, None)) is not None}
    merged = dataclasses.replace(plant, **given)
    check_section(merged, "plant")
    return merged


def world_arguments(plant: PlantSection, *, x0: Pose2D | None = None) -> list[str]:
    """The world simulator's flags for ``plant`` (every key has its flag), from ``x0`` if
    given, else from ``plant.start_pose``."""
    pose = x0 if x0 is not None else Pose2D(*plant.start_pose)
    # One word with '=': a value starting with '-' would otherwise read as an option.
    out = [f"--x0={pose.x_m!r},{pose.y_m!r},{pose.theta_rad!r}", f"--seed={plant.seed}"]
    return out + [f"{f.flag}={float(getattr(plant, f.key))!r}" for f in PLANT_FLAGS]
