"""Wire-level faults the simulated firmware can put on its feedback stream (no I/O)."""

from __future__ import annotations

import random
from typing import Final

from drivers.kobuki.protocol import HEADER

__all__ = ["WireFaults"]

# The GPI spare words as the firmware writes them (4080, 0, 0); an injected inner header
# replaces them, which no decoder reads.
_GPI_SPARE: Final = b"\xf0\x0f\x00\x00\x00\x00"
_GPI_SPARE_WITH_HEADER: Final = b"\xaa\x55\x00\x00\x00\x00"


class WireFaults:
    """Pending faults, each consumed by the next packet(s). The caller serialises access.

    garbage: random bytes before the next packet; corrupt: packets whose checksum is
    flipped; false_headers: packets preceded by ``AA 55`` and a random length (the
    swallowing case); inner_headers: packets with ``AA 55`` inside their payload;
    split: packets written in two parts (partial reads on the host).
    """

    def __init__(self, rng: random.Random) -> None:
        self._rng = rng
        self.garbage = 0
        self.corrupt = 0
        self.false_headers = 0
        self.inner_headers = 0
        self.split = 0

    def payload(self, payload: bytes) -> bytes:
        if self.inner_headers and _GPI_SPARE in payload:
            self.inner_headers -= 1
            return payload.replace(_GPI_SPARE, _GPI_SPARE_WITH_HEADER)
        return payload

    def chunks(self, packet: bytes) -> list[bytes]:
        """The bytes to write for ``packet``, in one or two writes."""
        rng = self._rng
        prefix = b""
        if self.garbage:
            prefix += rng.randbytes(self.garbage)
            self.garbage = 0
        if self.false_headers:
            self.false_headers -= 1
            prefix += HEADER + bytes([rng.randrange(90, 256), 1, 15])
        if self.corrupt:
            self.corrupt -= 1
            packet = packet[:-1] + bytes([packet[-1] ^ 0x5A])
        data = prefix + packet
        if self.split:
            self.split -= 1
            cut = rng.randrange(1, len(data))
            return [data[:cut], data[cut:]]
        return [data]
