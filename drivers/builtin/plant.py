"""``plant:``: the in-process simulated robot, base and pose source (options: ``[plant]``);
``odometry:?start=x,y,theta``: the pose from the base's own odometry (no options)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from drivers.driver_url import DriverUrl
from drivers.hal import Base, Pose2D, PoseSource
from drivers.odometry_pose import OdometryPoseSource, start_from_url
from drivers.options import build_options
from drivers.plant_options import PlantOptions
from drivers.registry import DriverContext, DriverSpec

# The plant itself (and numpy with it) is imported when a plant is opened, so checking a
# config or running qbotctl does not pay for it.

__all__ = ["ODOMETRY", "PLANT"]

SECTION = "plant"


def _options(url: DriverUrl, table: Mapping[str, Any]) -> PlantOptions:
    url.only()
    return build_options(PlantOptions, table, SECTION)


def _check(url: DriverUrl, table: Mapping[str, Any]) -> None:
    _options(url, table)


def _open_base(url: DriverUrl, table: Mapping[str, Any], context: DriverContext) -> Base:
    from drivers.plant import DiffDrivePlant
    from drivers.plant_driver import PlantBase, plant_params

    p = _options(url, table)
    plant = DiffDrivePlant(plant_params(p, context.wheel_base_m), pose=Pose2D(*p.start_pose))
    return PlantBase(plant, context.clock, advance=True)


def _open_pose(
    url: DriverUrl, table: Mapping[str, Any], context: DriverContext, base: Base
) -> PoseSource:
    from drivers.plant_driver import PlantBase, plant_pose_source

    if not isinstance(base, PlantBase):
        raise url.error("the plant's pose needs the plant as the base (plant:)")
    return plant_pose_source(base.plant, _options(url, table), context.clock)


PLANT = DriverSpec(
    "plant", open_base=_open_base, open_pose=_open_pose, check=_check, section=SECTION,
    paired=True, stops_alone=False,
    about="the in-process simulated robot (both base and pose source)",
)  # fmt: skip


def _check_odometry(url: DriverUrl, table: Mapping[str, Any]) -> None:
    start_from_url(url)


def _open_odometry(
    url: DriverUrl, table: Mapping[str, Any], context: DriverContext, base: Base
) -> PoseSource:
    return OdometryPoseSource(base, start_from_url(url))


ODOMETRY = DriverSpec(
    "odometry", open_pose=_open_odometry, check=_check_odometry,
    about="the base's wheel odometry from a start pose (?start=x,y,theta)",
)  # fmt: skip
