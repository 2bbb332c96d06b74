"""Incremental Kobuki stream parser: finds packets in a byte stream, drops and counts the rest.

Unlike the official finder it buffers the stream and takes exactly the bytes a packet
needs, and a rejected candidate restarts the search one byte after its header, so a real
packet hidden behind a false ``AA 55`` is never lost. A candidate is accepted only when

* its checksum passes and its sub-payload chain fills the declared length exactly, and
* no ``AA 55`` that starts inside it begins a rival: a complete, valid packet whose first
  sub-payload is one real packets start with. A false header in garbage that happens to
  swallow a real packet (and pass the checksum) thus loses to the real packet.

While such a rival is still incomplete (or its first sub-payload not yet visible) the
parser waits for more bytes, at most one maximal packet (about 260 bytes). Random
``AA 55`` pairs inside real data almost never look like a packet start, so real packets
are not delayed in practice.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import Enum

from drivers.kobuki.protocol import HEADER, MAX_PAYLOAD_LEN, MIN_PAYLOAD_LEN, checksum

__all__ = ["PacketParser", "ParserStats"]

logger = logging.getLogger(__name__)

_HEAD = 0xAA
# Keep the buffer bounded even if a caller feeds megabytes at once.
_MAX_BUFFER = 64 * 1024
# Sub-payload (id, length) pairs a real packet of either direction can start with.
_FIRST_LENGTHS: dict[int, frozenset[int]] = {
    1: frozenset({4, 15}),
    3: frozenset({3}),
    4: frozenset({1, 7}),
    5: frozenset({6}),
    6: frozenset({2}),
    9: frozenset({2}),
    10: frozenset({1, 2, 4}),
    11: frozenset({1, 2, 4}),
    12: frozenset({2}),
    13: frozenset({13} | {2 + 6 * n for n in range(1, 9)}),
    14: frozenset({1}),
    16: frozenset({16}),
    19: frozenset({12}),
    21: frozenset({13}),
}


class _Verdict(Enum):
    VALID = 1
    INCOMPLETE = 2
    BAD_CHECKSUM = 3
    MALFORMED = 4


@dataclass(frozen=True, slots=True)
class ParserStats:
    """What the parser accepted and dropped since it was created.

    garbage_bytes: bytes skipped while looking for a header.
    bad_checksum / malformed: candidates rejected by their checksum, by a length below the
    minimum, or by a sub-payload chain that does not fill the payload.
    swallowing: checksum-valid candidates rejected because a real packet starts inside them.
    """

    packets: int
    garbage_bytes: int
    bad_checksum: int
    malformed: int
    swallowing: int

    @property
    def dropped(self) -> int:
        return self.bad_checksum + self.malformed + self.swallowing


def _chain_fills(buf: bytes | bytearray, start: int, stop: int) -> bool:
    i = start
    while i < stop:
        if stop - i < 2:
            return False
        i += 2 + buf[i + 1]
    return i == stop


def _whole_packets(data: bytes) -> list[bytes] | None:
    """The payloads if ``data`` is exactly a run of valid packets with no ``AA 55`` inside
    any, which the search below would accept as they stand (no rival can start inside)."""
    out = []
    h, n = 0, len(data)
    while h < n:
        if n - h < 4 + MIN_PAYLOAD_LEN or data[h] != _HEAD or data[h + 1] != HEADER[1]:
            return None
        end = h + 4 + data[h + 2]
        if end > n or data[h + 2] < MIN_PAYLOAD_LEN or checksum(data[h + 2 : end]):
            return None
        if data.find(HEADER, h + 1, end + 1) >= 0 or not _chain_fills(data, h + 3, end - 1):
            return None
        out.append(data[h + 3 : end - 1])
        h = end
    return out


class PacketParser:
    """Feed bytes as they arrive; get back the payloads of complete, valid packets."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._packets = 0
        self._garbage = 0
        self._bad_checksum = 0
        self._malformed = 0
        self._swallowing = 0

    def stats(self) -> ParserStats:
        return ParserStats(
            self._packets, self._garbage, self._bad_checksum, self._malformed, self._swallowing
        )

    def reset(self) -> None:
        """Forget buffered bytes (after a reconnect); the counters keep counting."""
        self._buf.clear()

    def feed(self, data: bytes | bytearray | memoryview) -> list[bytes]:
        """Add bytes; return the payloads (sub-payloads, without header, length or checksum)."""
        buf = self._buf
        if not buf and type(data) is bytes and data:
            payloads = _whole_packets(data)
            if payloads is not None:  # the usual read: one packet, or a few
                self._packets += len(payloads)
                return payloads
        buf += data
        out: list[bytes] = []
        pos = 0
        while True:
            h = buf.find(HEADER, pos)
            if h < 0:
                # a last AA not yet looked at may begin the next header
                keep = 1 if len(buf) > pos and buf[-1] == _HEAD else 0
                self._garbage += len(buf) - pos - keep
                pos = len(buf) - keep
                break
            self._garbage += h - pos
            pos = h
            verdict = self._verdict(h)
            if verdict is _Verdict.BAD_CHECKSUM:
                self._bad_checksum += 1
                pos = h + 1
                continue
            if verdict is _Verdict.MALFORMED:
                self._malformed += 1
                pos = h + 1
                continue
            rival = self._inner_rival(h)
            if rival is _Verdict.VALID:
                # A complete packet starts inside this candidate, so the candidate is the
                # false header (or its tail is); resynchronise just after its header.
                if verdict is _Verdict.VALID:
                    self._swallowing += 1
                else:
                    self._malformed += 1
                pos = h + 1
                continue
            if verdict is _Verdict.INCOMPLETE or rival is _Verdict.INCOMPLETE:
                break
            end = h + 4 + buf[h + 2]
            out.append(bytes(buf[h + 3 : end - 1]))
            self._packets += 1
            pos = end
        del buf[:pos]
        if len(buf) > _MAX_BUFFER:
            self._garbage += len(buf)
            buf.clear()
        return out

    def _verdict(self, h: int) -> _Verdict:
        buf = self._buf
        if h + 3 > len(buf):
            return _Verdict.INCOMPLETE
        length = buf[h + 2]
        if not MIN_PAYLOAD_LEN <= length <= MAX_PAYLOAD_LEN:
            return _Verdict.MALFORMED
        end = h + 4 + length
        if end > len(buf):
            return _Verdict.INCOMPLETE
        if checksum(buf[h + 2 : end]) != 0:
            return _Verdict.BAD_CHECKSUM
        if not _chain_fills(buf, h + 3, end - 1):
            return _Verdict.MALFORMED
        return _Verdict.VALID

    def _inner_rival(self, h: int) -> _Verdict | None:
        """VALID if a complete packet starts inside the candidate at ``h``; INCOMPLETE if one
        might still; None otherwise."""
        buf = self._buf
        if h + 3 > len(buf):
            return None
        span_end = min(h + 4 + buf[h + 2], len(buf))
        pending = False
        i = buf.find(HEADER, h + 1, span_end + 1)
        while 0 <= i < span_end:
            # Only a candidate that starts the way real packets start can be a rival: a
            # random AA 55 inside real data that passes the checksum by chance cannot.
            if self._plausible_start(i):
                verdict = self._verdict(i)
                if verdict is _Verdict.VALID:
                    return _Verdict.VALID
                pending = pending or verdict is _Verdict.INCOMPLETE
            i = buf.find(HEADER, i + 1, span_end + 1)
        return _Verdict.INCOMPLETE if pending else None

    def _plausible_start(self, i: int) -> bool:
        """Whether the candidate at ``i`` starts as a real packet does (True if not yet known)."""
        buf = self._buf
        if i + 5 > len(buf):
            return True
        length, sub_id, sub_len = buf[i + 2], buf[i + 3], buf[i + 4]
        lengths = _FIRST_LENGTHS.get(sub_id)
        return lengths is not None and sub_len in lengths and sub_len + 2 <= length
