"""Bounded little-endian cursors: the only place that calls ``struct`` for NatNet payloads."""

from __future__ import annotations

import struct
from typing import Final

from drivers.natnet.protocol import NatNetDecodeError

__all__ = ["Reader", "Vec3", "Quat", "Writer"]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

_I16: Final = struct.Struct("<h")
_U16: Final = struct.Struct("<H")
_I32: Final = struct.Struct("<i")
_U32: Final = struct.Struct("<I")
_U64: Final = struct.Struct("<Q")
_F32: Final = struct.Struct("<f")
_F64: Final = struct.Struct("<d")
_VEC3: Final = struct.Struct("<3f")
_QUAT: Final = struct.Struct("<4f")
MAX_COUNT: Final = 1 << 20


class Reader:
    """Reads fields from ``data[start:end]``; running past ``end`` raises NatNetDecodeError."""

    __slots__ = ("_data", "end", "pos")

    def __init__(self, data: bytes, start: int = 0, end: int | None = None) -> None:
        self._data = data
        self.pos = start
        self.end = len(data) if end is None else end

    @property
    def remaining(self) -> int:
        """Bytes left before ``end``."""
        return self.end - self.pos

    def _take(self, codec: struct.Struct) -> tuple[object, ...]:
        pos = self.pos
        new = pos + codec.size
        if new > self.end:
            raise NatNetDecodeError(f"truncated: need {codec.size} bytes at offset {pos}")
        self.pos = new
        return codec.unpack_from(self._data, pos)

    def i16(self) -> int:
        """A signed 16-bit integer."""
        return self._take(_I16)[0]  # type: ignore[return-value]

    def u16(self) -> int:
        """An unsigned 16-bit integer."""
        return self._take(_U16)[0]  # type: ignore[return-value]

    def i32(self) -> int:
        """A signed 32-bit integer."""
        return self._take(_I32)[0]  # type: ignore[return-value]

    def u32(self) -> int:
        """An unsigned 32-bit integer."""
        return self._take(_U32)[0]  # type: ignore[return-value]

    def u64(self) -> int:
        """An unsigned 64-bit integer."""
        return self._take(_U64)[0]  # type: ignore[return-value]

    def f32(self) -> float:
        """An IEEE-754 single."""
        return self._take(_F32)[0]  # type: ignore[return-value]

    def f64(self) -> float:
        """An IEEE-754 double."""
        return self._take(_F64)[0]  # type: ignore[return-value]

    def vec3(self) -> Vec3:
        """Three singles (x, y, z)."""
        return self._take(_VEC3)  # type: ignore[return-value]

    def quat(self) -> Quat:
        """Four singles (qx, qy, qz, qw)."""
        return self._take(_QUAT)  # type: ignore[return-value]

    def floats(self, count: int) -> tuple[float, ...]:
        """``count`` singles."""
        size = 4 * count
        if count < 0 or self.pos + size > self.end:
            raise NatNetDecodeError(f"truncated: need {count} floats at offset {self.pos}")
        values = struct.unpack_from(f"<{count}f", self._data, self.pos)
        self.pos += size
        return values

    def ints(self, count: int) -> tuple[int, ...]:
        """``count`` signed 32-bit integers."""
        size = 4 * count
        if count < 0 or self.pos + size > self.end:
            raise NatNetDecodeError(f"truncated: need {count} ints at offset {self.pos}")
        values = struct.unpack_from(f"<{count}i", self._data, self.pos)
        self.pos += size
        return values

    def count(self, min_item_bytes: int) -> int:
        """An i32 item count, checked against the bytes that remain."""
        value = self.i32()
        if value < 0 or value > MAX_COUNT or value * min_item_bytes > self.remaining:
            raise NatNetDecodeError(f"implausible count {value} at offset {self.pos - 4}")
        return value

    def cstr(self) -> str:
        """A NUL-terminated string (undecodable bytes become U+FFFD)."""
        nul = self._data.find(b"\0", self.pos, self.end)
        if nul < 0:
            raise NatNetDecodeError(f"unterminated string at offset {self.pos}")
        text = self._data[self.pos : nul].decode("utf-8", errors="replace")
        self.pos = nul + 1
        return text

    def fixed_str(self, size: int) -> str:
        """A NUL-padded string in a ``size``-byte field (garbage after the NUL ignored)."""
        raw = self.raw(size)
        return raw.split(b"\0", 1)[0].decode("utf-8", errors="replace")

    def raw(self, size: int) -> bytes:
        """``size`` bytes as they are."""
        if size < 0 or self.pos + size > self.end:
            raise NatNetDecodeError(f"truncated: need {size} bytes at offset {self.pos}")
        value = self._data[self.pos : self.pos + size]
        self.pos += size
        return bytes(value)

    def expect_end(self, what: str) -> None:
        """Raise unless every byte up to ``end`` was consumed."""
        if self.pos != self.end:
            raise NatNetDecodeError(f"{what}: {self.end - self.pos} unexpected trailing bytes")


class Writer:
    """Appends little-endian fields to a bytearray."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray()

    def i16(self, value: int) -> None:
        """A signed 16-bit integer."""
        self.buf += _I16.pack(value)

    def u16(self, value: int) -> None:
        """An unsigned 16-bit integer."""
        self.buf += _U16.pack(value)

    def i32(self, value: int) -> None:
        """A signed 32-bit integer."""
        self.buf += _I32.pack(value)

    def u32(self, value: int) -> None:
        """An unsigned 32-bit integer."""
        self.buf += _U32.pack(value)

    def u64(self, value: int) -> None:
        """An unsigned 64-bit integer."""
        self.buf += _U64.pack(value)

    def f32(self, value: float) -> None:
        """An IEEE-754 single."""
        self.buf += _F32.pack(value)

    def f64(self, value: float) -> None:
        """An IEEE-754 double."""
        self.buf += _F64.pack(value)

    def vec3(self, value: Vec3) -> None:
        """Three singles."""
        self.buf += _VEC3.pack(*value)

    def quat(self, value: Quat) -> None:
        """Four singles."""
        self.buf += _QUAT.pack(*value)

    def floats(self, values: tuple[float, ...]) -> None:
        """Singles, no count."""
        self.buf += struct.pack(f"<{len(values)}f", *values)

    def ints(self, values: tuple[int, ...]) -> None:
        """Signed 32-bit integers, no count."""
        self.buf += struct.pack(f"<{len(values)}i", *values)

    def cstr(self, text: str) -> None:
        """A NUL-terminated UTF-8 string."""
        data = text.encode("utf-8")
        if b"\0" in data:
            raise ValueError(f"string contains NUL: {text!r}")
        self.buf += data + b"\0"

    def fixed_str(self, text: str, size: int) -> None:
        """A string NUL-padded to ``size`` bytes (at least one NUL)."""
        data = text.encode("utf-8")
        if len(data) >= size or b"\0" in data:
            raise ValueError(f"string does not fit {size - 1} bytes: {text!r}")
        self.buf += data.ljust(size, b"\0")

    def raw(self, data: bytes) -> None:
        """Bytes as they are."""
        self.buf += data

    def size_prefix(self) -> int:
        """Reserve an i32 size field; pass the result to ``fill_size`` after the section."""
        self.buf += b"\0\0\0\0"
        return len(self.buf)

    def fill_size(self, mark: int) -> None:
        """Write the byte count since ``mark`` into the field just before it."""
        _I32.pack_into(self.buf, mark - 4, len(self.buf) - mark)
