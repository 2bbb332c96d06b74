"""The state message, encoded with precompiled structs: the same bytes as msgpack's packer.

``schema.encode_tick`` (the reference) builds a dict of lists and packs it (2.7 us back to
back, 30 us on a busy telemetry thread); this writes the identical msgpack (a 13-entry
fixmap, keys in the documented order, every float as float64, ``seq`` in msgpack's smallest
int form, ``pose_age`` nil when not finite) from three precompiled ``struct.Struct`` packs
and one join, 1.1 us back to back. A float field holding an int is written as a float
(SCHEMA.md documents floats); the tests compare both encoders on random ticks.
"""

from __future__ import annotations

import math
import struct
from functools import lru_cache
from typing import Final

import msgpack

from qbotd.runtime.records import TickRecord

__all__ = ["encode_state"]


def _key(name: str) -> bytes:
    encoded = name.encode()
    return bytes([0xA0 | len(encoded)]) + encoded


_F: Final = b"\xcb"  # msgpack float64
_HEAD: Final = b"\x8d" + _key("seq")  # fixmap of 13 entries
# t, stamp, pose[3], nominal[3], error[3], u[2], then the key "mode"
_A_CONST: Final = (
    _key("t") + _F, _key("stamp") + _F,
    _key("pose") + b"\x93" + _F, _F, _F,
    _key("nominal") + b"\x93" + _F, _F, _F,
    _key("error") + b"\x93" + _F, _F, _F,
    _key("u") + b"\x92" + _F, _F,
)  # fmt: skip
_A: Final = struct.Struct(">" + "".join(f"{len(c)}sd" for c in _A_CONST) + "5s")
_MODE_KEY: Final = _key("mode")
# gains[6], then the key "pose_age"
_B_CONST: Final = (_key("gains") + b"\x96" + _F, _F, _F, _F, _F, _F)
_B: Final = struct.Struct(">" + "".join(f"{len(c)}sd" for c in _B_CONST) + "9s")
_AGE_KEY: Final = _key("pose_age")
_LATE: Final = _key("lateness") + _F
_COMPUTE: Final = _key("compute") + _F
# pose_age finite: float64, lateness, compute; else nil, lateness, compute
_C_AGE: Final = struct.Struct(f">1sd{len(_LATE)}sd{len(_COMPUTE)}sd")
_C_NIL: Final = struct.Struct(f">{len(_LATE) + 1}sd{len(_COMPUTE)}sd")
# then pose_measured[3]
_MEASURED: Final = _key("pose_measured") + b"\x93" + _F
_D: Final = struct.Struct(f">{len(_MEASURED)}sd1sd1sd")
_NIL_LATE: Final = b"\xc0" + _LATE


def _uint(value: int) -> bytes:
    if value < 0x80:
        return bytes((value,))
    if value < 0x100:
        return b"\xcc" + bytes((value,))
    if value < 0x10000:
        return b"\xcd" + value.to_bytes(2, "big")
    if value < 0x100000000:
        return b"\xce" + value.to_bytes(4, "big")
    return b"\xcf" + value.to_bytes(8, "big")


@lru_cache(maxsize=32)
def _str(text: str) -> bytes:
    packed: bytes = msgpack.packb(text, use_bin_type=True)
    return packed


def encode_state(rec: TickRecord) -> bytes:
    """``qbot/<id>/state`` payload of one tick (SCHEMA.md, "state")."""
    c = _A_CONST
    pose, nominal, error, u, g = rec.pose, rec.nominal, rec.error, rec.u, rec.gains
    seq = rec.seq
    a = _A.pack(
        c[0], rec.t_s, c[1], rec.stamp_s,
        c[2], pose[0], c[3], pose[1], c[4], pose[2],
        c[5], nominal[0], c[6], nominal[1], c[7], nominal[2],
        c[8], error[0], c[9], error[1], c[10], error[2],
        c[11], u[0], c[12], u[1], _MODE_KEY,
    )  # fmt: skip
    b = _B.pack(_B_CONST[0], g[0], _F, g[1], _F, g[2], _F, g[3], _F, g[4], _F, g[5], _AGE_KEY)
    age = rec.pose_age_s
    if math.isfinite(age):
        tail = _C_AGE.pack(_F, age, _LATE, rec.lateness_s, _COMPUTE, rec.compute_s)
    else:
        tail = _C_NIL.pack(_NIL_LATE, rec.lateness_s, _COMPUTE, rec.compute_s)
    m = rec.pose_measured
    measured = _D.pack(_MEASURED, m[0], _F, m[1], _F, m[2])
    head = _HEAD + (bytes((seq,)) if 0 <= seq < 0x80 else _uint(seq))
    return b"".join((head, a, _str(rec.mode), b, tail, measured))
