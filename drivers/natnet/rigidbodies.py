"""The client's fast path: a frame's rigid bodies and timing read straight from the bytes.

``read_frame`` (``drivers.natnet.frame_codec``) builds an object for every marker set,
marker, skeleton, asset and analog channel; the client uses none of them. A
``BodyExtractor`` is compiled once per bitstream version (``extractor_for``) and reads
only the frame number, the top-level rigid bodies and the tail (timestamps, params). The
sections it does not use are skipped: from NatNet 4.1 by their byte-count prefixes, before
by sizes computed from their counts (a marker set's name is found by its NUL). Every count,
size and offset is checked against the packet's end, so malformed bytes raise
NatNetDecodeError and nothing else; for every frame ``read_frame`` accepts it gives the same
values (tests/natnet/test_natnet_rigidbodies.py). Inside a section 4.1+ skips by its size,
a frame whose skipped sections are corrupt can still give its rigid bodies.
"""

from __future__ import annotations

import struct
from typing import Final, NamedTuple

from drivers.natnet.protocol import HEADER_BYTES, MessageId, NatNetDecodeError, NatNetVersion
from drivers.natnet.wire import MAX_COUNT

__all__ = ["BodyExtractor", "BodyFrame", "BodyRecord", "extractor_for"]

# (id, x, y, z, qx, qy, qz, qw, mean_error, params); params is 1 (tracking valid) before 2.6,
# which carries none.
BodyRecord = tuple[int, float, float, float, float, float, float, float, float, int]

_HEADER: Final = struct.Struct("<HH")
_I32: Final = struct.Struct("<i")
_COUNT_SIZE: Final = struct.Struct("<ii")
_BODY_3: Final = struct.Struct("<i8fh")  # 3.0+: id, position, orientation, error, params
_BODY_HEAD: Final = struct.Struct("<i7fi")  # before 3.0: id, pose, marker count
_F32: Final = struct.Struct("<f")
_F32_I16: Final = struct.Struct("<fh")
_FRAME_ID: Final = int(MessageId.FRAME_OF_DATA)
_VALID_BEFORE_2_6: Final = 1
# The sections of a 4.1+ frame by their smallest item (as read_frame checks the counts):
# marker sets, unlabeled markers, rigid bodies, skeletons, assets, labeled markers, force
# plates, devices.
_SECTIONS_4_1: Final = (5, 12, 38, 8, 12, 16, 8, 8)
_BODIES_4_1: Final = 2


class BodyFrame(NamedTuple):
    """What the client reads from one frame (a NamedTuple: the cheapest immutable value to
    build once per frame). Fields a version lacks are None; ticks are the server's clock."""

    frame_number: int
    bodies: tuple[BodyRecord, ...]
    timestamp_s: float | None
    mid_exposure_ticks: int | None
    transmit_ticks: int | None
    params: int | None


def _tail(v: NatNetVersion) -> tuple[struct.Struct, tuple[int, int, int, int]]:
    """The fixed tail after the last section and where its timestamp, mid-exposure,
    transmit and params fields sit in the unpacked tuple (-1: absent)."""
    fmt, fields = "<", []
    if not v.at_least(3, 0):
        fmt, fields = fmt + "f", ["latency"]
    fmt, fields = fmt + "II", [*fields, "timecode", "subframe"]
    if v.at_least(2, 7):
        fmt, fields = fmt + "d", [*fields, "timestamp"]
    elif v.at_least(2, 6):
        fmt, fields = fmt + "f", [*fields, "timestamp"]
    if v.at_least(3, 0):
        fmt, fields = fmt + "QQQ", [*fields, "mid", "received", "transmit"]
    if v.at_least(4, 1):
        fmt, fields = fmt + "II", [*fields, "precision_s", "precision_fraction"]
    if v.at_least(2, 6):
        fmt, fields = fmt + "h", [*fields, "params"]
    fmt, fields = fmt + "i", [*fields, "eod"]
    where = tuple(
        fields.index(f) if f in fields else -1 for f in ("timestamp", "mid", "transmit", "params")
    )
    return struct.Struct(fmt), where  # type: ignore[return-value]


def _fail(what: str, pos: int) -> NatNetDecodeError:
    return NatNetDecodeError(f"{what} at offset {pos}")


def _walk_4_1(data: bytes | bytearray, pos: int, end: int) -> tuple[tuple[BodyRecord, ...], int]:
    """The rigid bodies of a 4.1+ frame and where its tail starts: every section is skipped
    by its (count, byte count) prefix, checked as ``read_frame`` checks it (one function,
    no calls per section: this runs once per frame)."""
    unpack = _COUNT_SIZE.unpack_from
    bodies: tuple[BodyRecord, ...] = ()
    for section, min_item_bytes in enumerate(_SECTIONS_4_1):
        if pos + 8 > end:
            raise _fail("truncated section header", pos)
        n, size = unpack(data, pos)
        left = end - pos - 8
        if n < 0 or n > MAX_COUNT or n * min_item_bytes > left + 4:
            raise _fail(f"implausible count {n}", pos)
        if size < 0 or size > left:
            raise _fail(f"section size {size} exceeds the {left} bytes left", pos + 4)
        pos += 8
        if section == _BODIES_4_1:
            if size != 38 * n:
                raise _fail(f"rigid-body section size {size} does not match its {n} items", pos)
            bodies = tuple([_BODY_3.unpack_from(data, p) for p in range(pos, pos + size, 38)])
        pos += size
    return bodies, pos


class BodyExtractor:
    """The rigid bodies of version ``version``'s frames, compiled once (see the module)."""

    __slots__ = ("_devices", "_marker_bytes", "_plates", "_sized", "_tail", "_v26", "_v30",
                 "_where", "version")  # fmt: skip

    def __init__(self, version: NatNetVersion) -> None:
        if not version.at_least(2, 5):
            raise NatNetDecodeError(f"NatNet {version} frames are not supported (2.5 or newer)")
        self.version = version
        self._sized = version.at_least(4, 1)
        self._v26, self._v30 = version.at_least(2, 6), version.at_least(3, 0)
        self._plates, self._devices = version.at_least(2, 9), version.at_least(2, 11)
        self._marker_bytes = 20 + (2 if self._v26 else 0) + (4 if self._v30 else 0)
        self._tail, self._where = _tail(version)

    def from_packet(self, data: bytes | bytearray, length: int) -> BodyFrame:
        """A whole NAT_FRAMEOFDATA datagram in ``data[:length]`` (header checked)."""
        if length < HEADER_BYTES or length > len(data):
            raise NatNetDecodeError(f"packet of {length} bytes is shorter than its header")
        message_id, size = _HEADER.unpack_from(data, 0)
        if message_id != _FRAME_ID:
            raise NatNetDecodeError(f"message {message_id} is not a frame of data")
        if size + HEADER_BYTES != length:
            raise NatNetDecodeError(f"nDataBytes {size} but the packet carries {length - 4}")
        try:
            return self._extract(data, HEADER_BYTES, length)
        except struct.error as exc:  # a guard below missed a bound: still the codec's error
            raise NatNetDecodeError(f"truncated frame: {exc}") from None

    def from_payload(self, data: bytes | bytearray, start: int, end: int) -> BodyFrame:
        """A frame payload in ``data[start:end]``; raises NatNetDecodeError."""
        try:
            return self._extract(data, start, end)
        except struct.error as exc:  # a guard above missed a bound: still the codec's error
            raise NatNetDecodeError(f"truncated frame: {exc}") from None

    # ---- the walk --------------------------------------------------------------------------
    def _extract(self, data: bytes | bytearray, start: int, end: int) -> BodyFrame:
        if end - start < 4:
            raise _fail("truncated frame number", start)
        frame_number = _I32.unpack_from(data, start)[0]
        pos = start + 4
        if self._sized:
            bodies, pos = _walk_4_1(data, pos, end)
        else:
            pos = self._skip_marker_sets(data, pos, end)
            n = self._count(data, pos, end, 12)
            pos += 4 + 12 * n
            bodies, pos = self._bodies(data, pos, end)
            pos = self._skip_skeletons(data, pos, end)
            n = self._count(data, pos, end, 16)
            pos += 4 + self._marker_bytes * n
            if self._plates:
                pos = self._skip_analog(data, pos, end)
            if self._devices:
                pos = self._skip_analog(data, pos, end)
        tail = self._tail
        if pos + tail.size != end:
            raise _fail(f"frame tail of {end - pos} bytes (expected {tail.size})", pos)
        values = tail.unpack_from(data, pos)
        if values[-1] != 0:
            raise _fail(f"end-of-data tag is {values[-1]:#x}, not 0", end - 4)
        t, mid, transmit, params = self._where
        return BodyFrame(
            frame_number, bodies, None if t < 0 else values[t], None if mid < 0 else values[mid],
            None if transmit < 0 else values[transmit], None if params < 0 else values[params],
        )  # fmt: skip

    @staticmethod
    def _count(data: bytes | bytearray, pos: int, end: int, min_item_bytes: int) -> int:
        if pos + 4 > end:
            raise _fail("truncated count", pos)
        n: int = _I32.unpack_from(data, pos)[0]
        if n < 0 or n > MAX_COUNT or n * min_item_bytes > end - pos - 4:
            raise _fail(f"implausible count {n}", pos)
        return n

    def _skip_marker_sets(self, data: bytes | bytearray, pos: int, end: int) -> int:
        n = self._count(data, pos, end, 5)
        pos += 4
        for _ in range(n):
            nul = data.find(b"\0", pos, end)
            if nul < 0:
                raise _fail("unterminated marker-set name", pos)
            m = self._count(data, nul + 1, end, 12)
            pos = nul + 5 + 12 * m
        return pos

    def _bodies(self, data: bytes | bytearray, pos: int, end: int
                ) -> tuple[tuple[BodyRecord, ...], int]:  # fmt: skip
        if self._v30:
            n = self._count(data, pos, end, 38)
            pos += 4
            stop = pos + 38 * n
            return tuple([_BODY_3.unpack_from(data, p) for p in range(pos, stop, 38)]), stop
        n = self._count(data, pos, end, 36)
        pos += 4
        bodies = []
        for _ in range(n):
            record, pos = self._body_2x(data, pos, end)
            bodies.append(record)
        return tuple(bodies), pos

    def _body_2x(self, data: bytes | bytearray, pos: int, end: int) -> tuple[BodyRecord, int]:
        """One rigid body of a 2.x stream (its marker lists skipped)."""
        if pos + 36 > end:
            raise _fail("truncated rigid body", pos)
        head = _BODY_HEAD.unpack_from(data, pos)
        markers = self._count(data, pos + 32, end, 20)
        pos += 36 + 20 * markers
        if self._v26:
            if pos + 6 > end:
                raise _fail("truncated rigid body", pos)
            error, params = _F32_I16.unpack_from(data, pos)
            pos += 6
        else:
            if pos + 4 > end:
                raise _fail("truncated rigid body", pos)
            error, params = _F32.unpack_from(data, pos)[0], _VALID_BEFORE_2_6
            pos += 4
        return (*head[:8], error, params), pos

    def _skip_skeletons(self, data: bytes | bytearray, pos: int, end: int) -> int:
        n = self._count(data, pos, end, 8)
        pos += 4
        for _ in range(n):
            if self._v30:
                bones = self._count(data, pos + 4, end, 38)
                pos += 8 + 38 * bones
            else:
                bones = self._count(data, pos + 4, end, 36)
                pos += 8
                for _ in range(bones):
                    pos = self._body_2x(data, pos, end)[1]
        return pos

    def _skip_analog(self, data: bytes | bytearray, pos: int, end: int) -> int:
        n = self._count(data, pos, end, 8)
        pos += 4
        for _ in range(n):
            channels = self._count(data, pos + 4, end, 4)
            pos += 8
            for _ in range(channels):
                samples = self._count(data, pos, end, 4)
                pos += 4 + 4 * samples
        return pos


# Extractors are immutable once made; two threads making one at once both get a valid one.
_EXTRACTORS: dict[NatNetVersion, BodyExtractor] = {}


def extractor_for(version: NatNetVersion) -> BodyExtractor:
    """The compiled extractor of ``version`` (one per version, made on first use)."""
    extractor = _EXTRACTORS.get(version)
    if extractor is None:
        extractor = _EXTRACTORS[version] = BodyExtractor(version)
    return extractor
