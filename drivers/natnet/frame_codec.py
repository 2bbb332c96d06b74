"""NAT_FRAMEOFDATA payload reader and writer for NatNet 2.5 to 4.2 (one layout table, two ways)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Final, TypeVar

from drivers.natnet.frame import (
    AnalogDevice,
    Asset,
    FrameOfData,
    LabeledMarker,
    MarkerSet,
    RigidBody,
    Skeleton,
)
from drivers.natnet.protocol import NatNetDecodeError, NatNetVersion
from drivers.natnet.wire import Reader, Writer

__all__ = ["read_frame", "write_frame"]

T = TypeVar("T")
END_OF_DATA: Final = 0


def _rigid_body_min_bytes(v: NatNetVersion) -> int:
    return 38 if v.at_least(3, 0) else 36


def _read_rigid_body(r: Reader, v: NatNetVersion) -> RigidBody:
    body_id = r.i32()
    position = r.vec3()
    orientation = r.quat()
    positions: tuple[tuple[float, float, float], ...] = ()
    ids: tuple[int, ...] = ()
    sizes: tuple[float, ...] = ()
    if not v.at_least(3, 0):
        n = r.count(20)
        flat = r.floats(3 * n)
        positions = tuple(zip(flat[0::3], flat[1::3], flat[2::3], strict=True))
        ids = r.ints(n)
        sizes = r.floats(n)
    mean_error = r.f32()
    params = r.i16() if v.at_least(2, 6) else None
    return RigidBody(body_id, position, orientation, mean_error, params, positions, ids, sizes)


def _write_rigid_body(w: Writer, body: RigidBody, v: NatNetVersion) -> None:
    w.i32(body.id)
    w.vec3(body.position)
    w.quat(body.orientation)
    if not v.at_least(3, 0):
        n = len(body.marker_positions)
        if len(body.marker_ids) != n or len(body.marker_sizes) != n:
            raise ValueError("rigid body marker positions, ids and sizes differ in length")
        w.i32(n)
        for position in body.marker_positions:
            w.vec3(position)
        w.ints(body.marker_ids)
        w.floats(body.marker_sizes)
    w.f32(body.mean_error or 0.0)
    if v.at_least(2, 6):
        w.i16(body.params if body.params is not None else 1)


def _read_marker(r: Reader, v: NatNetVersion) -> LabeledMarker:
    marker_id = r.i32()
    position = r.vec3()
    size = r.f32()
    params = r.i16() if v.at_least(2, 6) else None
    residual = r.f32() if v.at_least(3, 0) else None
    return LabeledMarker(marker_id, position, size, params, residual)


def _write_marker(w: Writer, marker: LabeledMarker, v: NatNetVersion) -> None:
    w.i32(marker.id)
    w.vec3(marker.position)
    w.f32(marker.size)
    if v.at_least(2, 6):
        w.i16(marker.params or 0)
    if v.at_least(3, 0):
        w.f32(marker.residual or 0.0)


def _read_marker_set(r: Reader, v: NatNetVersion) -> MarkerSet:
    name = r.cstr()
    n = r.count(12)
    return MarkerSet(name, tuple(r.vec3() for _ in range(n)))


def _read_skeleton(r: Reader, v: NatNetVersion) -> Skeleton:
    skeleton_id = r.i32()
    n = r.count(_rigid_body_min_bytes(v))
    return Skeleton(skeleton_id, tuple(_read_rigid_body(r, v) for _ in range(n)))


def _read_asset(r: Reader, v: NatNetVersion) -> Asset:
    asset_id = r.i32()
    n = r.count(38)
    bodies = tuple(_read_rigid_body(r, v) for _ in range(n))
    m = r.count(26)
    return Asset(asset_id, bodies, tuple(_read_marker(r, v) for _ in range(m)))


def _read_analog(r: Reader, v: NatNetVersion) -> AnalogDevice:
    device_id = r.i32()
    n = r.count(4)
    channels = []
    for _ in range(n):
        frames = r.count(4)
        channels.append(r.floats(frames))
    return AnalogDevice(device_id, tuple(channels))


def _read_section(
    r: Reader, v: NatNetVersion, min_bytes: int, item: Callable[[Reader, NatNetVersion], T]
) -> tuple[T, ...]:
    n = r.count(min_bytes)
    if not v.at_least(4, 1):
        return tuple(item(r, v) for _ in range(n))
    size = r.i32()
    if size < 0 or size > r.remaining:
        raise NatNetDecodeError(f"section size {size} exceeds the {r.remaining} bytes left")
    end = r.pos + size
    items = tuple(item(r, v) for _ in range(n))
    if r.pos != end:
        raise NatNetDecodeError(f"section size {size} does not match its {n} items")
    return items


def read_frame(
    data: bytes, version: NatNetVersion, start: int = 0, end: int | None = None
) -> FrameOfData:
    """Decode a frame payload (without the 4-byte header); raises NatNetDecodeError."""
    v = version
    if not v.at_least(2, 5):
        raise NatNetDecodeError(f"NatNet {v} frames are not supported (2.5 or newer)")
    r = Reader(data, start, end)
    frame_number = r.i32()
    marker_sets = _read_section(r, v, 5, _read_marker_set)
    unlabeled = _read_section(r, v, 12, lambda r, v: r.vec3())
    bodies = _read_section(r, v, _rigid_body_min_bytes(v), _read_rigid_body)
    skeletons = _read_section(r, v, 8, _read_skeleton)
    assets = _read_section(r, v, 12, _read_asset) if v.at_least(4, 1) else ()
    markers = _read_section(r, v, 16, _read_marker)
    plates = _read_section(r, v, 8, _read_analog) if v.at_least(2, 9) else ()
    devices = _read_section(r, v, 8, _read_analog) if v.at_least(2, 11) else ()
    latency = r.f32() if not v.at_least(3, 0) else None
    timecode = r.u32()
    subframe = r.u32()
    timestamp: float | None = None
    if v.at_least(2, 7):
        timestamp = r.f64()
    elif v.at_least(2, 6):
        timestamp = r.f32()
    mid = received = transmit = None
    if v.at_least(3, 0):
        mid, received, transmit = r.u64(), r.u64(), r.u64()
    precision_s = precision_fraction = None
    if v.at_least(4, 1):
        precision_s, precision_fraction = r.u32(), r.u32()
    params = r.i16() if v.at_least(2, 6) else None
    eod = r.i32()
    if eod != END_OF_DATA:
        raise NatNetDecodeError(f"end-of-data tag is {eod:#x}, not 0")
    r.expect_end("frame")
    return FrameOfData(
        frame_number, marker_sets, unlabeled, bodies, skeletons, assets, markers, plates,
        devices, latency, timecode, subframe, timestamp, mid, received, transmit,
        precision_s, precision_fraction, params, v,
    )  # fmt: skip


def _write_section(
    w: Writer, v: NatNetVersion, items: tuple[T, ...], item: Callable[[T], None]
) -> None:
    w.i32(len(items))
    mark = w.size_prefix() if v.at_least(4, 1) else 0
    for value in items:
        item(value)
    if mark:
        w.fill_size(mark)


def write_frame(frame: FrameOfData, version: NatNetVersion) -> bytes:
    """Encode a frame payload (without the header) in ``version``'s layout.

    Fields the version does not carry are left out; missing ones it needs are written as
    zero (params of a rigid body as 1, tracking valid).
    """
    v = version
    if not v.at_least(2, 5):
        raise ValueError(f"NatNet {v} frames are not supported (2.5 or newer)")
    w = Writer()
    w.i32(frame.frame_number)

    def marker_set(ms: MarkerSet) -> None:
        w.cstr(ms.name)
        w.i32(len(ms.markers))
        for position in ms.markers:
            w.vec3(position)

    def skeleton(sk: Skeleton) -> None:
        w.i32(sk.id)
        w.i32(len(sk.bones))
        for bone in sk.bones:
            _write_rigid_body(w, bone, v)

    def asset(a: Asset) -> None:
        w.i32(a.id)
        w.i32(len(a.rigid_bodies))
        for body in a.rigid_bodies:
            _write_rigid_body(w, body, v)
        w.i32(len(a.markers))
        for marker in a.markers:
            _write_marker(w, marker, v)

    def analog(d: AnalogDevice) -> None:
        w.i32(d.id)
        w.i32(len(d.channels))
        for samples in d.channels:
            w.i32(len(samples))
            w.floats(samples)

    _write_section(w, v, frame.marker_sets, marker_set)
    _write_section(w, v, frame.unlabeled_markers, w.vec3)
    _write_section(w, v, frame.rigid_bodies, lambda b: _write_rigid_body(w, b, v))
    _write_section(w, v, frame.skeletons, skeleton)
    if v.at_least(4, 1):
        _write_section(w, v, frame.assets, asset)
    _write_section(w, v, frame.labeled_markers, lambda m: _write_marker(w, m, v))
    if v.at_least(2, 9):
        _write_section(w, v, frame.force_plates, analog)
    if v.at_least(2, 11):
        _write_section(w, v, frame.devices, analog)
    if not v.at_least(3, 0):
        w.f32(frame.latency or 0.0)
    w.u32(frame.timecode)
    w.u32(frame.timecode_subframe)
    if v.at_least(2, 7):
        w.f64(frame.timestamp_s or 0.0)
    elif v.at_least(2, 6):
        w.f32(frame.timestamp_s or 0.0)
    if v.at_least(3, 0):
        w.u64(frame.mid_exposure_ticks or 0)
        w.u64(frame.data_received_ticks or 0)
        w.u64(frame.transmit_ticks or 0)
    if v.at_least(4, 1):
        w.u32(frame.precision_s or 0)
        w.u32(frame.precision_fraction or 0)
    if v.at_least(2, 6):
        w.i16(frame.params or 0)
    w.i32(END_OF_DATA)
    return bytes(w.buf)
