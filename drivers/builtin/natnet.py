"""``natnet://HOST[:COMMAND_PORT]?body=ID&multicast=GROUP&data_port=P&local=IP``: OptiTrack
Motive's NatNet stream through the pose pipeline (options: ``[natnet]``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from drivers.driver_url import DriverUrl
from drivers.errors import NotConnectedError
from drivers.hal import Base, PoseSource
from drivers.natnet.options import NatNetOptions, options_for_url
from drivers.options import build_options
from drivers.registry import DriverContext, DriverSpec

__all__ = ["NATNET"]

SECTION = "natnet"


def _options(url: DriverUrl, table: Mapping[str, Any]) -> NatNetOptions:
    return options_for_url(url, build_options(NatNetOptions, table, SECTION), SECTION)


def _check(url: DriverUrl, table: Mapping[str, Any]) -> None:
    _options(url, table)


def _preflight(url: DriverUrl, table: Mapping[str, Any]) -> None:
    _options(url, table).check_host(SECTION)


def _open(
    url: DriverUrl, table: Mapping[str, Any], context: DriverContext, base: Base
) -> PoseSource:
    from drivers.natnet.client import NatNetClient
    from drivers.pose.pipeline import PosePipeline
    from drivers.pose.projection import GroundProjection, UpAxis
    from drivers.pose.source import MocapPoseSource

    n = _options(url, table)
    n.check_host(SECTION)  # what depends on this machine, only when opening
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
        raise NotConnectedError(f"no NatNet server info from {n.server}:{n.command_port}: {causes}")
    projection = GroundProjection(
        up_axis=UpAxis.Y if n.up_axis == "y" else UpAxis.Z, yaw_offset_rad=n.yaw_offset_rad,
        frame_rotation_rad=n.frame_rotation_rad,
    )
    pipeline = PosePipeline(projection, max_age_s=max(0.1, 2 * context.pose_fresh_s))
    source = MocapPoseSource(client, n.rigid_body_id, pipeline)
    source.first_pose_timeout_s = n.first_pose_timeout_s
    return source


NATNET = DriverSpec(
    "natnet", open_pose=_open, check=_check, preflight=_preflight, section=SECTION,
    about="a rigid body of OptiTrack Motive's NatNet stream (the host is the server)",
)  # fmt: skip
