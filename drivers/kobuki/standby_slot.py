"""The slot a simulated firmware shares with its standby pacer: the latest packet and how
to carry it on, in a few hundred bytes of memory both processes map.

Why: the simulated firmware is Python; a host that freezes one vCPU while a thread of the
world simulator holds the GIL stops every thread of that process, and the base falls
silent for 100-150 ms: a silence no real Kobuki (a microcontroller) has, and one the
daemon rightly faults on (deploy/SIMULATION.md, "The simulated base under load"). The
pacer (``drivers.kobuki.standby``) is a process of its own, so that GIL cannot stop it:
when the firmware is late it writes the packet the firmware would have written, carried
on from the latest one at the wheels' speeds, for at most ``cover_s`` after it.

Ownership: the firmware writes a packet and publishes it under the slot's lock (a POSIX
record lock, so one process at a time; within the firmware, its own lock orders its
threads); the pacer reads and sends under the same lock, taken without waiting. So a
packet is never sent twice and never out of order: the firmware, resuming, sees what the
pacer sent (``taken``) and stamps its next packet with the time really passed, later
than the last of them. At each tick's start the firmware reads the pacer's count bare
(``sent_bare``) and takes the lock only when the pacer did send.

A holder that stopped: the firmware writes when it asked for the lock (``held_s``, before
the request, cleared as it lets go). A hold older than a period and a half is a firmware
thread stopped inside it (a frozen vCPU: the thread is pinned and cannot move; or the
lock came back to a thread that then waits for its process's GIL, held by a thread that
froze, which is why the time is written before the request, not after the lock came);
the pacer then sends without the lock (``stolen`` counts those sends). A pacer's send
never writes ``held_s``: it writes back only the fields it owns. The firmware, resuming in its
hold, checks the count just before it writes and drops its packet if the pacer went
first (it would be older than the pacer's); it publishes only after its write, and not
at all if the pacer stood in between (``FirmwareStandby.offer``), so that what goes out
next goes after the pacer's. What is left: a firmware stopped in the few bytecodes
between that check and its write, or in the middle of its publish (a torn slot), sends
one packet out of order.
"""

from __future__ import annotations

import contextlib
import fcntl
import mmap
import os
import struct
import tempfile
import time
from collections.abc import Callable, Iterator
from typing import Any, Final

from drivers.kobuki.protocol import frame

__all__ = ["MAX_STANDBY", "StandbySlot", "after_timestamp", "carried_on", "timestamp_of"]

MAX_STANDBY: Final = 32  # packets one publish may be carried on for (their times are kept)
# enabled, sent (since the latest publish), n_payload, ready (the pacer runs), total_sent;
# base_s (the publish),
# last_s (the latest packet, either side's), period_s, grace_s, cover_s, left and right
# wheel ticks/s, heading rate (centi-degrees/s); held_s (when the firmware asked for the
# lock, 0 when free), stolen (the pacer's sends without the lock, under a stopped holder); then
# MAX_STANDBY send times, the payload.
_HEAD: Final = struct.Struct("<iiiiQdddddddddQ")
_ENABLED, _SENT, _N, _READY, _TOTAL, _BASE, _LAST, _PERIOD, _GRACE, _COVER = range(10)
_RATES: Final = slice(10, 13)
_HELD_S, _STOLEN = 13, 14
_HELD_AT: Final = struct.calcsize("<iiiiQdddddddd")
_STOLEN_AT: Final = _HELD_AT + 8
_TOTAL_AT: Final = struct.calcsize("<iiii")
_LAST_AT: Final = struct.calcsize("<iiiiQd")
_U64: Final = struct.Struct("<Q")
_SENT_FIELD: Final = struct.Struct("<i")
_SENT_AT: Final = struct.calcsize("<" + "i" * _SENT)  # the ints before it
_TIMES: Final = struct.Struct(f"<{MAX_STANDBY}d")
_TIME: Final = struct.Struct("<d")
_PAYLOAD_AT: Final = _HEAD.size + _TIMES.size
_PAYLOAD_MAX: Final = 256
SIZE: Final = _PAYLOAD_AT + _PAYLOAD_MAX
# Where the carried-on values sit in the synthesised payload (drivers.kobuki.sensors):
# the basic sensors' timestamp (ms) and encoders, the inertial heading (centi-degrees).
_U16: Final = struct.Struct("<H")
_I16: Final = struct.Struct("<h")
_TIMESTAMP_AT, _LEFT_AT, _RIGHT_AT, _ANGLE_AT = 2, 7, 9, 24


def carried_on(payload: bytes, dt_s: float, *, left_tps: float, right_tps: float,
               rate_cdeg_s: float) -> bytes:  # fmt: skip
    """``payload`` carried on ``dt_s``: timestamp, encoders and heading advanced at the
    wheels' and the heading's rates; the rest (switches, levels) as they were."""
    out = bytearray(payload)
    (ts,) = _U16.unpack_from(out, _TIMESTAMP_AT)
    _U16.pack_into(out, _TIMESTAMP_AT, (ts + round(dt_s * 1000.0)) & 0xFFFF)
    for at, tps in ((_LEFT_AT, left_tps), (_RIGHT_AT, right_tps)):
        (ticks,) = _U16.unpack_from(out, at)
        _U16.pack_into(out, at, (ticks + round(tps * dt_s)) & 0xFFFF)
    (angle,) = _I16.unpack_from(out, _ANGLE_AT)
    turned = round(angle + rate_cdeg_s * dt_s)
    _I16.pack_into(out, _ANGLE_AT, (turned + 18000) % 36000 - 18000)
    return bytes(out)


def timestamp_of(payload: bytes) -> int:
    """The firmware's 16-bit millisecond clock in a synthesised payload."""
    return int(_U16.unpack_from(payload, _TIMESTAMP_AT)[0])


def after_timestamp(payload: bytes, floor_ms: int) -> bytes:
    """``payload``, its timestamp moved up to ``floor_ms`` if it is earlier (mod 2^16)."""
    if (timestamp_of(payload) - floor_ms) & 0xFFFF < 0x8000:
        return payload
    out = bytearray(payload)
    _U16.pack_into(out, _TIMESTAMP_AT, floor_ms & 0xFFFF)
    return bytes(out)


class StandbySlot:
    """The shared slot over file descriptor ``fd`` (``create()`` makes one)."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self._map = mmap.mmap(fd, SIZE)

    @classmethod
    def create(cls, period_s: float, cover_s: float, grace_s: float) -> StandbySlot:
        """A new slot in anonymous memory (a memfd; a deleted temp file where there is
        none): a packet is carried on once none went out for ``period_s + grace_s``, for at
        most ``cover_s`` after the firmware's latest."""
        if not period_s > 0.0 or grace_s < 0.0 or not 0.0 < cover_s <= MAX_STANDBY * period_s:
            raise ValueError("period_s must be > 0, grace_s >= 0, cover_s in (0, 32 periods]")
        memfd = getattr(os, "memfd_create", None)
        if memfd is not None:
            fd = memfd("kobuki-standby", 0)
        else:  # pragma: no cover - Linux has memfd_create
            fd, path = tempfile.mkstemp(prefix="kobuki-standby-")
            os.unlink(path)
        os.ftruncate(fd, SIZE)
        slot = cls(fd)
        _HEAD.pack_into(slot._map, 0, 0, 0, 0, 0, 0, 0.0, 0.0, period_s, grace_s, cover_s,
                        0.0, 0.0, 0.0, 0.0, 0)  # fmt: skip
        return slot

    def close(self) -> None:
        self._map.close()
        with contextlib.suppress(OSError):
            os.close(self.fd)

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the slot (the firmware's side: waits for the pacer's few microseconds), with
        the time it was asked for in ``held_s`` from before the request to the release."""
        _TIME.pack_into(self._map, _HELD_AT, time.monotonic())
        try:
            fcntl.lockf(self.fd, fcntl.LOCK_EX)
        except BaseException:
            _TIME.pack_into(self._map, _HELD_AT, 0.0)
            raise
        try:
            yield
        finally:
            _TIME.pack_into(self._map, _HELD_AT, 0.0)
            fcntl.lockf(self.fd, fcntl.LOCK_UN)

    def _head(self) -> list[Any]:
        return list(_HEAD.unpack_from(self._map, 0))

    # -- the firmware's side, under locked() ---------------------------------------------

    def taken(self) -> tuple[float, tuple[float, ...]]:
        """When the latest packet was published, and when the pacer sent packets since
        (monotonic times)."""
        head = self._head()
        sent = head[_SENT]
        return head[_BASE], _TIMES.unpack_from(self._map, _HEAD.size)[:sent] if sent else ()

    def pacer_timestamp_ms(self) -> int:
        """The timestamp of the pacer's latest packet since the publish (the published
        one's if none)."""
        head = self._head()
        base = timestamp_of(self._map[_PAYLOAD_AT : _PAYLOAD_AT + head[_N]])
        return int(base + round((head[_LAST] - head[_BASE]) * 1000.0)) & 0xFFFF

    def publish(self, base_s: float, payload: bytes, left_tps: float, right_tps: float,
                rate_cdeg_s: float) -> None:  # fmt: skip
        """``payload`` went out at ``base_s``: the pacer may carry it on from there."""
        if len(payload) > _PAYLOAD_MAX:
            self.disable()
            return
        head = self._head()
        head[_ENABLED], head[_SENT], head[_N] = 1, 0, len(payload)
        head[_BASE] = head[_LAST] = base_s
        head[_RATES] = (left_tps, right_tps, rate_cdeg_s)
        self._map[_PAYLOAD_AT : _PAYLOAD_AT + len(payload)] = payload
        _HEAD.pack_into(self._map, 0, *head)

    def disable(self) -> None:
        """Nothing to carry on (a silence, an unplug, a fault injected on purpose)."""
        head = self._head()
        head[_ENABLED] = head[_SENT] = 0
        _HEAD.pack_into(self._map, 0, *head)

    def set_ready(self, ready: bool) -> None:
        """Under ``locked()``: the pacer is running (it says so), or a new one is starting."""
        head = self._head()
        head[_READY] = int(ready)
        _HEAD.pack_into(self._map, 0, *head)

    @property
    def ready(self) -> bool:
        """Whether the pacer says it runs (read bare: one int)."""
        return bool(_HEAD.unpack_from(self._map, 0)[_READY])

    @property
    def sent_bare(self) -> int:
        """Packets the pacer sent since the latest publish, read without the lock (one
        aligned int: the pacer may send right after, as it may after a locked read)."""
        return int(_SENT_FIELD.unpack_from(self._map, _SENT_AT)[0])

    @property
    def stolen_bare(self) -> int:
        """The pacer's sends without the lock so far (read bare: an 8-byte counter)."""
        return int(_U64.unpack_from(self._map, _STOLEN_AT)[0])

    @property
    def total_sent(self) -> int:
        """Packets the pacer has sent in all (read bare: an 8-byte counter)."""
        return int(_HEAD.unpack_from(self._map, 0)[_TOTAL])

    # -- the pacer's side --------------------------------------------------------------

    def due(self, now_s: float) -> bool:
        """Whether a packet is due now, read without the lock (``serve`` checks again)."""
        return self._due(self._head(), now_s)

    @staticmethod
    def _due(head: list[Any], now_s: float) -> bool:
        return (
            bool(head[_ENABLED]) and head[_SENT] < MAX_STANDBY
            and now_s - head[_BASE] <= head[_COVER]
            and now_s >= head[_LAST] + head[_PERIOD] + head[_GRACE]
        )  # fmt: skip

    def serve(self, now_s: float, write: Callable[[bytes], object]) -> bool:
        """If the firmware is late, write its latest packet carried on to now; True if one
        went out. A lock held for a period and a half is a stopped holder: then without it."""
        try:
            fcntl.lockf(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # the firmware holds it: it is not late, unless it stopped there
            head = self._head()
            stopped = head[_HELD_S] > 0.0 and now_s - head[_HELD_S] >= head[_PERIOD] + head[
                _GRACE]  # fmt: skip
            return stopped and self._send(head, now_s, write, stolen=True)
        try:
            return self._send(self._head(), now_s, write, stolen=False)
        finally:
            fcntl.lockf(self.fd, fcntl.LOCK_UN)

    def _send(self, head: list[Any], now_s: float, write: Callable[[bytes], object], *,
              stolen: bool) -> bool:  # fmt: skip
        if not self._due(head, now_s):
            return False
        payload = bytes(self._map[_PAYLOAD_AT : _PAYLOAD_AT + head[_N]])
        left, right, rate = head[_RATES]
        write(frame(carried_on(payload, now_s - head[_BASE], left_tps=left,
                               right_tps=right, rate_cdeg_s=rate)))  # fmt: skip
        _TIME.pack_into(self._map, _HEAD.size + _TIME.size * head[_SENT], now_s)
        # Only the fields the pacer owns: held_s is the firmware's, written without the lock.
        _TIME.pack_into(self._map, _LAST_AT, now_s)
        _U64.pack_into(self._map, _TOTAL_AT, head[_TOTAL] + 1)
        _SENT_FIELD.pack_into(self._map, _SENT_AT, head[_SENT] + 1)
        if stolen:  # after the count: a holder that sees it has the send's time in taken()
            _U64.pack_into(self._map, _STOLEN_AT, head[_STOLEN] + 1)
        return True
