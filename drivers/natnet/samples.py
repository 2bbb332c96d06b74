"""What the NatNet client hands out: per-body samples and client statistics."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from drivers.natnet.messages import ServerInfo
from drivers.natnet.protocol import NatNetVersion
from drivers.natnet.wire import Quat, Vec3

__all__ = ["ClientStats", "LatencySource", "RigidBodySample"]


class LatencySource(Enum):
    """Where a sample's latency estimate came from."""

    SERVER = "server"  # (transmit - mid-exposure) ticks of the frame, plus the network allowance
    FIXED = "fixed"  # the configured fixed latency (no usable server timestamps)


@dataclass(frozen=True, slots=True)
class RigidBodySample:
    """The newest observation of one rigid body, in Motive's frame (metres, quaternion xyzw).

    received_s: ``time.monotonic()`` when the datagram was read.
    latency_s: estimated time from mid-exposure to ``received_s``; the pose was true at
    ``stamp_s = received_s - latency_s``.
    """

    rigid_body_id: int
    frame_number: int
    received_s: float
    position: Vec3
    orientation: Quat
    tracking_valid: bool
    mean_error_m: float | None
    latency_s: float
    latency_source: LatencySource
    server_timestamp_s: float | None
    natnet_version: NatNetVersion

    @property
    def stamp_s(self) -> float:
        """Monotonic time at which the pose was true."""
        return self.received_s - self.latency_s

    def age_s(self, now_s: float) -> float:
        """How old the pose is at monotonic time ``now_s``."""
        return now_s - self.stamp_s


@dataclass(frozen=True, slots=True)
class ClientStats:
    """Counters of a NatNet client since start().

    gaps: frame numbers skipped (sum of the holes). duplicates: repeated frame numbers.
    out_of_order: frames older than the newest, dropped. garbled: datagrams that did not
    decode. last_frame_age_s: seconds since the newest accepted frame, None before one.
    """

    packets: int
    frames: int
    gaps: int
    duplicates: int
    out_of_order: int
    garbled: int
    undecodable_before_server_info: int
    connects_sent: int
    keepalives_sent: int
    model_definition_requests: int
    model_definitions_received: int
    server_info: ServerInfo | None
    server_version: NatNetVersion | None
    last_frame_number: int | None
    last_frame_age_s: float | None
    rigid_body_ids: tuple[int, ...]
