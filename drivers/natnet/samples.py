"""What the NatNet client hands out: per-body samples and client statistics."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Final

from drivers.natnet.frame import FrameOfData
from drivers.natnet.messages import ServerInfo
from drivers.natnet.protocol import NatNetVersion
from drivers.natnet.rigidbodies import BodyFrame
from drivers.natnet.wire import Quat, Vec3

__all__ = [
    "ClientStats",
    "LatencySource",
    "RigidBodySample",
    "estimate_latency",
    "latency_from_ticks",
    "samples_from",
    "samples_of",
]

MAX_SERVER_LATENCY_S: Final = 1.0  # a longer server-side latency is a bad timestamp
_NO_VERSION: Final = NatNetVersion(0, 0)


class LatencySource(Enum):
    """Where a sample's latency estimate came from."""

    SERVER = "server"  # (transmit - mid-exposure) ticks of the frame, plus the network allowance
    FIXED = "fixed"  # the configured fixed latency (no usable server timestamps)


@dataclass(frozen=True, slots=True)
class RigidBodySample:
    """The newest observation of one rigid body, in Motive's frame (metres, quaternion xyzw).

    received_s: ``time.monotonic()`` when the datagram arrived (the kernel's stamp,
    ``drivers.natnet.arrival``; when it was read where there is none).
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
    resyncs: times the frame numbering was adopted again (drivers.natnet.sequence).
    foreign: datagrams dropped because they did not come from the server (drivers.natnet.
    origin); last_foreign_source: the (host, port) of the newest of them.
    server_address: the server's resolved address, the only source accepted.
    wakes: times the receive thread woke (one per datagram, or per poll period without one).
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
    resyncs: int = 0
    foreign: int = 0
    last_foreign_source: tuple[str, int] | None = None
    server_address: str = ""
    wakes: int = 0


def estimate_latency(
    frame: FrameOfData, clock_hz: int | None, fixed_latency_s: float, network_latency_s: float
) -> tuple[float, LatencySource]:
    """Mid-exposure to reception of a decoded frame (see ``latency_from_ticks``)."""
    return latency_from_ticks(
        frame.mid_exposure_ticks, frame.transmit_ticks, clock_hz, fixed_latency_s,
        network_latency_s,
    )  # fmt: skip


def latency_from_ticks(
    mid: int | None,
    transmit: int | None,
    clock_hz: int | None,
    fixed_latency_s: float,
    network_latency_s: float,
) -> tuple[float, LatencySource]:
    """Mid-exposure to reception: (transmit - mid-exposure) ticks over the server's clock
    plus the network allowance, else the fixed latency."""
    if clock_hz and mid and transmit and transmit >= mid:
        server_s = (transmit - mid) / clock_hz
        if server_s < MAX_SERVER_LATENCY_S:
            return server_s + network_latency_s, LatencySource.SERVER
    return fixed_latency_s, LatencySource.FIXED


def samples_of(
    frame: FrameOfData, received_s: float, latency_s: float, source: LatencySource
) -> dict[int, RigidBodySample]:
    """One sample per rigid body of ``frame``, by streaming id."""
    version = frame.version or _NO_VERSION
    return {
        body.id: RigidBodySample(
            body.id, frame.frame_number, received_s, body.position, body.orientation,
            body.tracking_valid, body.mean_error, latency_s, source, frame.timestamp_s, version,
        )  # fmt: skip
        for body in frame.rigid_bodies
    }


def samples_from(
    frame: BodyFrame,
    received_s: float,
    latency_s: float,
    source: LatencySource,
    version: NatNetVersion | None,
) -> dict[int, RigidBodySample]:
    """One sample per rigid body of an extracted frame, by streaming id (the client's path)."""
    v = version or _NO_VERSION
    number, stamp = frame.frame_number, frame.timestamp_s
    return {
        b[0]: RigidBodySample(
            b[0], number, received_s, (b[1], b[2], b[3]), (b[4], b[5], b[6], b[7]),
            bool(b[9] & 1), b[8], latency_s, source, stamp, v,
        )  # fmt: skip
        for b in frame.bodies
    }
