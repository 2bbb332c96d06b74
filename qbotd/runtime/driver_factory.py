"""Drivers through one factory: pose source natnet | odometry | plant, drive sink kobuki | plant.

The only module of qbotd that knows the concrete driver classes. Start-up failures are
StartupError with a diagnosis a user can act on.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from drivers.hal import Pose2D
from drivers.kobuki.driver import KobukiBase
from drivers.natnet.client import NatNetClient
from drivers.plant import DiffDrivePlant
from drivers.pose.pipeline import PosePipeline
from drivers.pose.projection import GroundProjection, UpAxis
from drivers.pose.source import MocapPoseSource
from qbotd.config import Config
from qbotd.runtime.hal import Base, OdometryPoseSource, PlantBase, PoseSourceLike
from qbotd.sim.plant import plant_from_config, plant_pose_source

__all__ = ["Drivers", "StartupError", "make_drivers"]

logger = logging.getLogger(__name__)


class StartupError(RuntimeError):
    """A driver could not be brought up; the message says what to check."""


@dataclass
class Drivers:
    """The opened drivers; ``plant`` is set when the in-process plant is used (caller steps it)."""

    base: Base
    pose: PoseSourceLike
    plant: DiffDrivePlant | None = None
    names: dict[str, str] = field(default_factory=dict)

    def close(self) -> None:
        """Stop the base (explicitly) and close everything."""
        try:
            self.base.stop()
        finally:
            self.pose.close()
            self.base.close()


def _kobuki(config: Config) -> KobukiBase:
    k = config.kobuki
    # One silence limit: the driver goes offline at the same [safety] feedback_timeout_s
    # the daemon's safety check faults at.
    base = KobukiBase.from_url(
        k.port,
        watchdog_s=k.watchdog_s,
        stream_timeout_s=config.safety.feedback_timeout_s,
        use_gyro_heading=k.use_gyro_heading,
    )
    if not base.wait_online(k.connect_timeout_s):
        health = base.health()
        base.close()
        raise StartupError(
            f"no Kobuki feedback on {k.port} within {k.connect_timeout_s:g} s "
            f"(connected: {health.connected}, last error: {health.last_error}); check the cable, "
            "that the base is switched on, the udev rule (deploy/99-kobuki.rules) and the "
            "dialout group"
        )
    return base


def _natnet(config: Config) -> MocapPoseSource:
    n = config.natnet
    client = NatNetClient(
        n.server,
        command_port=n.command_port,
        data_port=n.data_port,
        multicast_group=n.multicast_group or None,
        local_interface=n.local_interface,
        fixed_latency_s=n.fixed_latency_s,
        resync_frames=n.resync_frames,
        rigid_body_id=n.rigid_body_id,
        diagnosis_log_period_s=n.diagnosis_log_period_s,
    )
    client.start()
    if not client.wait_for_server_info(n.connect_timeout_s):
        causes = "; ".join(client.diagnose(n.rigid_body_id))
        client.close()
        raise StartupError(f"no NatNet server info from {n.server}:{n.command_port}: {causes}")
    projection = GroundProjection(
        up_axis=UpAxis.Y if n.up_axis == "y" else UpAxis.Z, yaw_offset_rad=n.yaw_offset_rad
    )
    pipeline = PosePipeline(projection, max_age_s=max(0.1, 2 * config.safety.pose_fresh_s))
    return MocapPoseSource(client, n.rigid_body_id, pipeline)


def make_drivers(config: Config) -> Drivers:
    """Open the drivers the config names (raises StartupError)."""
    if config.drive_sink == "plant":
        plant = DiffDrivePlant(plant_from_config(config), pose=Pose2D(*config.plant.start_pose))
        source = plant_pose_source(plant, config.plant)
        return Drivers(PlantBase(plant), source, plant, {"base": "plant", "pose": "plant"})
    if config.pose_source == "natnet":
        config.natnet.check_host("natnet")  # ConfigError before waiting for the base
    base = _kobuki(config)
    try:
        if config.pose_source == "natnet":
            pose: PoseSourceLike = _natnet(config)
        else:
            pose = OdometryPoseSource(base, Pose2D(*config.kobuki.odometry_start_pose))
    except Exception:
        base.close()
        raise
    return Drivers(
        base, pose, None, {"base": f"kobuki {config.kobuki.port}", "pose": config.pose_source}
    )
