"""The values of one NAT_FRAMEOFDATA, as frozen dataclasses (positions in Motive's frame)."""

from __future__ import annotations

from dataclasses import dataclass

from drivers.natnet.protocol import FrameParams, NatNetVersion, RigidBodyParams
from drivers.natnet.wire import Quat, Vec3

__all__ = [
    "AnalogDevice",
    "Asset",
    "FrameOfData",
    "LabeledMarker",
    "MarkerSet",
    "RigidBody",
    "Skeleton",
]


@dataclass(frozen=True, slots=True)
class MarkerSet:
    """A named marker set and its bare marker positions."""

    name: str
    markers: tuple[Vec3, ...] = ()


@dataclass(frozen=True, slots=True)
class RigidBody:
    """One rigid body of a frame.

    id: the streaming id (for skeleton bones: skeleton id << 16 | bone id).
    position: (x, y, z) in Motive units (metres by default).
    orientation: quaternion (qx, qy, qz, qw).
    mean_error: mean marker error (NatNet >= 2.0), None before.
    params: the params word (NatNet >= 2.6); bit 0 is "tracking valid". None before 2.6.
    marker_positions, marker_ids, marker_sizes: per-body marker lists (NatNet < 3.0 only).
    """

    id: int
    position: Vec3
    orientation: Quat
    mean_error: float | None = None
    params: int | None = None
    marker_positions: tuple[Vec3, ...] = ()
    marker_ids: tuple[int, ...] = ()
    marker_sizes: tuple[float, ...] = ()

    @property
    def tracking_valid(self) -> bool:
        """The tracking-valid bit; streams older than 2.6 carry none, so they count as valid."""
        if self.params is None:
            return True
        return bool(self.params & RigidBodyParams.TRACKING_VALID)


@dataclass(frozen=True, slots=True)
class Skeleton:
    """A skeleton: its id and its bones as rigid bodies."""

    id: int
    bones: tuple[RigidBody, ...] = ()


@dataclass(frozen=True, slots=True)
class LabeledMarker:
    """A labeled (or point-cloud) marker; params from 2.6, residual from 3.0."""

    id: int
    position: Vec3
    size: float
    params: int | None = None
    residual: float | None = None


@dataclass(frozen=True, slots=True)
class Asset:
    """A trained markerset asset (NatNet >= 4.1): its rigid bodies and markers."""

    id: int
    rigid_bodies: tuple[RigidBody, ...] = ()
    markers: tuple[LabeledMarker, ...] = ()


@dataclass(frozen=True, slots=True)
class AnalogDevice:
    """A force plate or a device: its id and, per channel, the samples of this frame."""

    id: int
    channels: tuple[tuple[float, ...], ...] = ()


@dataclass(frozen=True, slots=True)
class FrameOfData:
    """One frame of motion-capture data.

    Fields a version does not carry are None (or empty). Timing:
    latency: the 2.x float before the timecode (in practice a running time in seconds).
    timestamp_s: seconds since Motive started (2.6+; float32 in 2.6, float64 from 2.7).
    mid_exposure_ticks, data_received_ticks, transmit_ticks: server high-resolution
    clock ticks (3.0+); divide by ServerInfo.high_res_clock_hz for seconds.
    precision_s, precision_fraction: external (PTP) clock, 4.1+.
    params: frame params (2.6+), see FrameParams.
    """

    frame_number: int
    marker_sets: tuple[MarkerSet, ...] = ()
    unlabeled_markers: tuple[Vec3, ...] = ()
    rigid_bodies: tuple[RigidBody, ...] = ()
    skeletons: tuple[Skeleton, ...] = ()
    assets: tuple[Asset, ...] = ()
    labeled_markers: tuple[LabeledMarker, ...] = ()
    force_plates: tuple[AnalogDevice, ...] = ()
    devices: tuple[AnalogDevice, ...] = ()
    latency: float | None = None
    timecode: int = 0
    timecode_subframe: int = 0
    timestamp_s: float | None = None
    mid_exposure_ticks: int | None = None
    data_received_ticks: int | None = None
    transmit_ticks: int | None = None
    precision_s: int | None = None
    precision_fraction: int | None = None
    params: int | None = None
    version: NatNetVersion | None = None

    @property
    def models_changed(self) -> bool:
        """Whether the server says the tracked-model list changed (reload descriptions)."""
        return self.params is not None and bool(self.params & FrameParams.MODELS_CHANGED)

    def rigid_body(self, body_id: int) -> RigidBody | None:
        """The rigid body with this streaming id, if the frame has it."""
        for body in self.rigid_bodies:
            if body.id == body_id:
                return body
        return None
