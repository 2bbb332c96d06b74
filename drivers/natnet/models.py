"""NAT_MODELDEF data descriptions (types 0 to 6) as frozen dataclasses."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from drivers.natnet.wire import Quat, Vec3

__all__ = [
    "AssetDescription",
    "AssetMarkerDescription",
    "CameraDescription",
    "DatasetType",
    "Description",
    "DeviceDescription",
    "ForcePlateDescription",
    "MarkerSetDescription",
    "ModelDefinitions",
    "RigidBodyDescription",
    "SkeletonDescription",
    "UnknownDescription",
]


class DatasetType(IntEnum):
    """The i32 type tag of each data description."""

    MARKER_SET = 0
    RIGID_BODY = 1
    SKELETON = 2
    FORCE_PLATE = 3
    DEVICE = 4
    CAMERA = 5
    ASSET = 6


@dataclass(frozen=True, slots=True)
class MarkerSetDescription:
    """A marker set's name and its marker names."""

    name: str
    marker_names: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class RigidBodyDescription:
    """A rigid body: name, streaming id, parent, pivot offset; 4.2 adds a rotation offset.

    marker_positions and marker_labels (required active labels) exist from 3.0,
    marker_names from 4.0.
    """

    name: str
    id: int
    parent_id: int = -1
    offset: Vec3 = (0.0, 0.0, 0.0)
    orientation_offset: Quat = (0.0, 0.0, 0.0, 1.0)
    marker_positions: tuple[Vec3, ...] = ()
    marker_labels: tuple[int, ...] = ()
    marker_names: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class SkeletonDescription:
    """A skeleton and the descriptions of its bones."""

    name: str
    id: int
    bones: tuple[RigidBodyDescription, ...] = ()


@dataclass(frozen=True, slots=True)
class ForcePlateDescription:
    """A force plate: geometry, 12x12 calibration matrix (row-major), 4 corners, channels."""

    id: int
    serial: str
    width: float
    length: float
    origin: Vec3
    calibration: tuple[float, ...]
    corners: tuple[float, ...]
    plate_type: int
    channel_data_type: int
    channel_names: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class DeviceDescription:
    """An analog device (e.g. NI-DAQ) and its channel names."""

    id: int
    name: str
    serial: str
    device_type: int
    channel_data_type: int
    channel_names: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class CameraDescription:
    """A camera's name and pose."""

    name: str
    position: Vec3
    orientation: Quat


@dataclass(frozen=True, slots=True)
class AssetMarkerDescription:
    """A marker of a trained-markerset asset."""

    name: str
    id: int
    position: Vec3
    size: float
    params: int


@dataclass(frozen=True, slots=True)
class AssetDescription:
    """A trained-markerset asset (4.1+)."""

    name: str
    asset_type: int
    id: int
    rigid_bodies: tuple[RigidBodyDescription, ...] = ()
    markers: tuple[AssetMarkerDescription, ...] = ()


@dataclass(frozen=True, slots=True)
class UnknownDescription:
    """A description of a type this codec does not know, kept as raw bytes (4.1+ only)."""

    type: int
    body: bytes


Description = (
    MarkerSetDescription
    | RigidBodyDescription
    | SkeletonDescription
    | ForcePlateDescription
    | DeviceDescription
    | CameraDescription
    | AssetDescription
    | UnknownDescription
)


@dataclass(frozen=True, slots=True)
class ModelDefinitions:
    """The datasets of one NAT_MODELDEF, in wire order.

    complete is False when an unknown type in a pre-4.1 stream (which has no per-dataset
    size) stopped decoding; the datasets before it are kept.
    """

    datasets: tuple[Description, ...] = ()
    complete: bool = True

    def rigid_bodies(self) -> tuple[RigidBodyDescription, ...]:
        """The top-level rigid-body descriptions."""
        return tuple(d for d in self.datasets if isinstance(d, RigidBodyDescription))

    def rigid_body(self, body_id: int) -> RigidBodyDescription | None:
        """The rigid body described with this streaming id, if any."""
        for description in self.rigid_bodies():
            if description.id == body_id:
                return description
        return None
