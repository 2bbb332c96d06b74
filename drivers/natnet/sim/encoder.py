"""The simulated Motive's frames as bytes in one ``struct.pack``, compiled once per version.

The scene's frames are always alike: no markers, skeletons or devices, zero or one rigid
body, zero timecode. So the whole packet is one precompiled ``struct.Struct`` per version
(and body count) whose empty sections are padding; each frame packs only what changes. The
bytes are ``write_frame``'s exactly (tests/natnet/test_natnet_sim_encoder.py).
"""

from __future__ import annotations

import struct
from operator import itemgetter
from typing import Final

from drivers.natnet.protocol import MessageId, NatNetVersion
from drivers.natnet.wire import Quat, Vec3

__all__ = ["FrameEncoder", "SceneBody"]

# id, position, orientation, mean error, params
SceneBody = tuple[int, Vec3, Quat, float, int]

_FRAME_ID: Final = int(MessageId.FRAME_OF_DATA)
_BODY_BYTES_4_1: Final = 38  # the rigid-body section's size prefix (4.1+) for one body
# The order of the values every frame supplies; a version's Struct picks its fields.
_NAMES: Final = ("msg", "size", "number", "one", "body_size", "id", "x", "y", "z", "qx", "qy",
                 "qz", "qw", "error", "body_params", "ts", "mid", "received", "transmit",
                 "precision_s", "precision_fraction", "params")  # fmt: skip


_Compiled = tuple[struct.Struct, "itemgetter[tuple[object, ...]]"]


def _compile(v: NatNetVersion, *, body: bool) -> _Compiled:
    sized, v26, v30 = v.at_least(4, 1), v.at_least(2, 6), v.at_least(3, 0)
    empty = "8x" if sized else "4x"  # a section with no items: count 0 (and size 0 from 4.1)
    fmt, names = ["<HHi", empty, empty], ["msg", "size", "number"]
    if body:
        fmt += ["ii" if sized else "i", "i7f", "" if v30 else "4x", "f", "h" if v26 else ""]
        names += (["one", "body_size"] if sized else ["one"]) + list(_NAMES[5:13]) + ["error"]
        names += ["body_params"] if v26 else []
    else:
        fmt.append(empty)
    sections_after = 2 + sized + v.at_least(2, 9) + v.at_least(2, 11)
    fmt.append(empty * sections_after)
    fmt.append("" if v30 else "4x")  # 2.x latency, 0.0
    fmt.append("8x")  # timecode and subframe, 0
    if v.at_least(2, 7):
        fmt, names = [*fmt, "d"], [*names, "ts"]
    elif v26:
        fmt, names = [*fmt, "f"], [*names, "ts"]
    if v30:
        fmt, names = [*fmt, "QQQ"], [*names, "mid", "received", "transmit"]
    if sized:
        fmt, names = [*fmt, "II"], [*names, "precision_s", "precision_fraction"]
    if v26:
        fmt, names = [*fmt, "h"], [*names, "params"]
    fmt.append("4x")  # end of data
    return struct.Struct("".join(fmt)), itemgetter(*(_NAMES.index(n) for n in names))


class FrameEncoder:
    """Whole NAT_FRAMEOFDATA packets of the simulated scene in ``version``'s layout."""

    __slots__ = ("_body", "_body_bytes", "_empty", "version")

    def __init__(self, version: NatNetVersion) -> None:
        self.version = version
        self._body = _compile(version, body=True)
        self._empty = _compile(version, body=False)
        self._body_bytes = _BODY_BYTES_4_1

    def encode(
        self,
        number: int,
        body: SceneBody | None,
        *,
        timestamp_s: float,
        ticks: tuple[int, int, int],
        precision: tuple[int, int],
        params: int,
    ) -> bytes:
        """Frame ``number`` with ``body`` (or none); ticks: mid-exposure, data received,
        transmit; precision: the PTP seconds and fraction."""
        codec, pick = self._body if body is not None else self._empty
        mid, received, transmit = ticks
        if body is None:
            values: tuple[object, ...] = (
                _FRAME_ID, codec.size - 4, number, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                0.0, 0, timestamp_s, mid, received, transmit, precision[0], precision[1], params,
            )  # fmt: skip
        else:
            body_id, (x, y, z), (qx, qy, qz, qw), error, body_params = body
            values = (
                _FRAME_ID, codec.size - 4, number, 1, self._body_bytes, body_id, x, y, z, qx, qy,
                qz, qw, error, body_params, timestamp_s, mid, received, transmit, precision[0],
                precision[1], params,
            )  # fmt: skip
        return codec.pack(*pick(values))
