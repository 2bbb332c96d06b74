"""When a datagram arrived: the kernel's receive stamp, carried to the reader's clock.

The receive thread reads a frame when it gets to run, which on a busy machine can be
milliseconds after the frame came (a vCPU the host froze, the GIL held by another thread):
timed by its read, the pose would look younger than it is, and the daemon would carry it
forward too little and take a stale one for fresh. Linux stamps each datagram as it
arrives when ``SO_TIMESTAMPNS`` is set on the socket (``CLOCK_REALTIME``, in a control
message of ``recvmsg``); the arrival is then the read's monotonic time less the real time
that went by since the stamp. Without a stamp (another kernel, the option refused) or
with one that cannot be right (the real-time clock was set in between: an age below zero
or over ``MAX_ARRIVAL_AGE_S``) the read's time is used.
"""

from __future__ import annotations

import logging
import socket
import struct
from collections.abc import Sequence
from typing import Final

__all__ = [
    "ANCILLARY_BYTES",
    "MAX_ARRIVAL_AGE_S",
    "arrival_s",
    "enable_arrival_stamps",
]

logger = logging.getLogger(__name__)

# asm-generic/socket.h's SO_TIMESTAMPNS_OLD (x86, ARM, arm64): a struct timespec of the
# platform's longs; 32-bit kernels give 8 bytes, 64-bit ones 16. Python does not name it.
SO_TIMESTAMPNS: Final = 35
SCM_TIMESTAMPNS: Final = SO_TIMESTAMPNS
ANCILLARY_BYTES: Final = socket.CMSG_SPACE(16)
# A datagram waits in the socket for at most a stall of the reader; an older stamp means
# the real-time clock moved.
MAX_ARRIVAL_AGE_S: Final = 1.0
_TIMESPEC64: Final = struct.Struct("=qq")
_TIMESPEC32: Final = struct.Struct("=ii")


def enable_arrival_stamps(sock: socket.socket) -> bool:
    """Ask the kernel to stamp each datagram of ``sock`` on arrival; False if it refuses."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    except OSError as exc:
        logger.info("no arrival stamps on this socket (%s): frames are timed by their read", exc)
        return False
    return True


def arrival_s(
    ancillary: Sequence[tuple[int, int, bytes]], read_s: float, read_real_s: float
) -> float:
    """When the datagram arrived, on the clock of ``read_s`` (its read; ``read_real_s`` is
    ``time.time()`` then): from its stamp among ``recvmsg``'s control messages, else
    ``read_s``."""
    for level, kind, data in ancillary:
        if level != socket.SOL_SOCKET or kind != SCM_TIMESTAMPNS:
            continue
        if len(data) >= _TIMESPEC64.size:
            seconds, nanoseconds = _TIMESPEC64.unpack_from(data)
        elif len(data) >= _TIMESPEC32.size:
            seconds, nanoseconds = _TIMESPEC32.unpack_from(data)
        else:
            return read_s
        waited_s = read_real_s - (seconds + nanoseconds * 1e-9)
        return read_s - waited_s if 0.0 <= waited_s <= MAX_ARRIVAL_AGE_S else read_s
    return read_s
