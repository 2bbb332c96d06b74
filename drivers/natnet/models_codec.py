"""NAT_MODELDEF payload reader and writer, version-parameterised (per-dataset size from 4.1)."""

from __future__ import annotations

from typing import Final

from drivers.natnet.models import (
    AssetDescription,
    AssetMarkerDescription,
    CameraDescription,
    DatasetType,
    Description,
    DeviceDescription,
    ForcePlateDescription,
    MarkerSetDescription,
    ModelDefinitions,
    RigidBodyDescription,
    SkeletonDescription,
    UnknownDescription,
)
from drivers.natnet.protocol import NatNetDecodeError, NatNetVersion
from drivers.natnet.wire import Reader, Writer

__all__ = ["read_model_definitions", "write_model_definitions"]

_KNOWN_TYPES: Final = frozenset(int(kind) for kind in DatasetType)


def _cstrs(r: Reader, n: int) -> tuple[str, ...]:
    return tuple(r.cstr() for _ in range(n))


def _read_rigid_body(r: Reader, v: NatNetVersion) -> RigidBodyDescription:
    name = r.cstr()
    body_id, parent_id = r.i32(), r.i32()
    offset = r.vec3()
    rotation = r.quat() if v.at_least(4, 2) else (0.0, 0.0, 0.0, 1.0)
    positions: tuple[tuple[float, float, float], ...] = ()
    labels: tuple[int, ...] = ()
    names: tuple[str, ...] = ()
    if v.at_least(3, 0):
        n = r.count(16)
        positions = tuple(r.vec3() for _ in range(n))
        labels = r.ints(n)
        if v.at_least(4, 0):
            names = _cstrs(r, n)
    return RigidBodyDescription(
        name, body_id, parent_id, offset, rotation, positions, labels, names
    )


def _write_rigid_body(w: Writer, d: RigidBodyDescription, v: NatNetVersion) -> None:
    w.cstr(d.name)
    w.i32(d.id)
    w.i32(d.parent_id)
    w.vec3(d.offset)
    if v.at_least(4, 2):
        w.quat(d.orientation_offset)
    if v.at_least(3, 0):
        n = len(d.marker_positions)
        labels = d.marker_labels or (0,) * n
        if len(labels) != n:
            raise ValueError("rigid body description: marker labels and positions differ")
        w.i32(n)
        for position in d.marker_positions:
            w.vec3(position)
        w.ints(labels)
        if v.at_least(4, 0):
            names = d.marker_names or tuple(f"Marker{i + 1}" for i in range(n))
            if len(names) != n:
                raise ValueError("rigid body description: marker names and positions differ")
            for marker_name in names:
                w.cstr(marker_name)


def _read_body(r: Reader, kind: int, v: NatNetVersion) -> Description:
    if kind == DatasetType.MARKER_SET:
        name = r.cstr()
        return MarkerSetDescription(name, _cstrs(r, r.count(1)))
    if kind == DatasetType.RIGID_BODY:
        return _read_rigid_body(r, v)
    if kind == DatasetType.SKELETON:
        name = r.cstr()
        skeleton_id = r.i32()
        n = r.count(21)
        return SkeletonDescription(
            name, skeleton_id, tuple(_read_rigid_body(r, v) for _ in range(n))
        )
    if kind == DatasetType.FORCE_PLATE:
        plate_id = r.i32()
        serial = r.cstr()
        width, length = r.f32(), r.f32()
        origin = r.vec3()
        calibration = r.floats(144)
        corners = r.floats(12)
        plate_type, data_type = r.i32(), r.i32()
        channels = _cstrs(r, r.count(1))
        return ForcePlateDescription(
            plate_id, serial, width, length, origin, calibration, corners, plate_type, data_type,
            channels,
        )  # fmt: skip
    if kind == DatasetType.DEVICE:
        device_id = r.i32()
        name, serial = r.cstr(), r.cstr()
        device_type, data_type = r.i32(), r.i32()
        return DeviceDescription(
            device_id, name, serial, device_type, data_type, _cstrs(r, r.count(1))
        )
    if kind == DatasetType.CAMERA:
        return CameraDescription(r.cstr(), r.vec3(), r.quat())
    if kind == DatasetType.ASSET:
        name = r.cstr()
        asset_type, asset_id = r.i32(), r.i32()
        bodies = tuple(_read_rigid_body(r, v) for _ in range(r.count(21)))
        markers = []
        for _ in range(r.count(23)):
            marker_name = r.cstr()
            markers.append(AssetMarkerDescription(marker_name, r.i32(), r.vec3(), r.f32(), r.i16()))
        return AssetDescription(name, asset_type, asset_id, bodies, tuple(markers))
    raise NatNetDecodeError(f"unknown data description type {kind}")


def read_model_definitions(
    data: bytes, version: NatNetVersion, start: int = 0, end: int | None = None
) -> ModelDefinitions:
    """Decode a NAT_MODELDEF payload; unknown types are skipped by size (4.1+)."""
    r = Reader(data, start, end)
    sized = version.at_least(4, 1)
    n = r.count(8 if sized else 4)
    datasets: list[Description] = []
    for _ in range(n):
        kind = r.i32()
        if not sized:
            if kind not in _KNOWN_TYPES:
                return ModelDefinitions(tuple(datasets), complete=False)
            datasets.append(_read_body(r, kind, version))
            continue
        size = r.i32()
        if size < 0 or size > r.remaining:
            raise NatNetDecodeError(f"description size {size} exceeds the {r.remaining} bytes left")
        body_end = r.pos + size
        if kind not in _KNOWN_TYPES:
            datasets.append(UnknownDescription(kind, r.raw(size)))
            continue
        sub = Reader(data, r.pos, body_end)
        datasets.append(_read_body(sub, kind, version))
        sub.expect_end(f"description type {kind}")
        r.pos = body_end
    r.expect_end("model definitions")
    return ModelDefinitions(tuple(datasets))


def _write_body(w: Writer, d: Description, v: NatNetVersion) -> None:  # noqa: C901
    if isinstance(d, MarkerSetDescription):
        w.cstr(d.name)
        w.i32(len(d.marker_names))
        for name in d.marker_names:
            w.cstr(name)
    elif isinstance(d, RigidBodyDescription):
        _write_rigid_body(w, d, v)
    elif isinstance(d, SkeletonDescription):
        w.cstr(d.name)
        w.i32(d.id)
        w.i32(len(d.bones))
        for bone in d.bones:
            _write_rigid_body(w, bone, v)
    elif isinstance(d, ForcePlateDescription):
        if len(d.calibration) != 144 or len(d.corners) != 12:
            raise ValueError("force plate: calibration needs 144 values and corners 12")
        w.i32(d.id)
        w.cstr(d.serial)
        w.f32(d.width)
        w.f32(d.length)
        w.vec3(d.origin)
        w.floats(d.calibration)
        w.floats(d.corners)
        w.i32(d.plate_type)
        w.i32(d.channel_data_type)
        w.i32(len(d.channel_names))
        for name in d.channel_names:
            w.cstr(name)
    elif isinstance(d, DeviceDescription):
        w.i32(d.id)
        w.cstr(d.name)
        w.cstr(d.serial)
        w.i32(d.device_type)
        w.i32(d.channel_data_type)
        w.i32(len(d.channel_names))
        for name in d.channel_names:
            w.cstr(name)
    elif isinstance(d, CameraDescription):
        w.cstr(d.name)
        w.vec3(d.position)
        w.quat(d.orientation)
    elif isinstance(d, AssetDescription):
        w.cstr(d.name)
        w.i32(d.asset_type)
        w.i32(d.id)
        w.i32(len(d.rigid_bodies))
        for body in d.rigid_bodies:
            _write_rigid_body(w, body, v)
        w.i32(len(d.markers))
        for m in d.markers:
            w.cstr(m.name)
            w.i32(m.id)
            w.vec3(m.position)
            w.f32(m.size)
            w.i16(m.params)
    else:
        w.raw(d.body)


def _type_of(d: Description) -> int:
    if isinstance(d, UnknownDescription):
        return d.type
    kinds: dict[type, DatasetType] = {
        MarkerSetDescription: DatasetType.MARKER_SET,
        RigidBodyDescription: DatasetType.RIGID_BODY,
        SkeletonDescription: DatasetType.SKELETON,
        ForcePlateDescription: DatasetType.FORCE_PLATE,
        DeviceDescription: DatasetType.DEVICE,
        CameraDescription: DatasetType.CAMERA,
        AssetDescription: DatasetType.ASSET,
    }
    return int(kinds[type(d)])


def write_model_definitions(models: ModelDefinitions, version: NatNetVersion) -> bytes:
    """Encode a NAT_MODELDEF payload in ``version``'s layout.

    Assets and unknown types exist only from 4.1 (they need the per-dataset size).
    """
    sized = version.at_least(4, 1)
    w = Writer()
    w.i32(len(models.datasets))
    for d in models.datasets:
        if not sized and isinstance(d, AssetDescription | UnknownDescription):
            raise ValueError(f"NatNet {version} cannot carry {type(d).__name__}")
        w.i32(_type_of(d))
        mark = w.size_prefix() if sized else 0
        _write_body(w, d, version)
        if mark:
            w.fill_size(mark)
    return bytes(w.buf)
