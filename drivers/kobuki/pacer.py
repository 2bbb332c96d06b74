"""The standby pacer's process: ``python -m drivers.kobuki.pacer`` (started by the simulated
firmware, ``drivers.kobuki.standby``; the slot it serves: ``drivers.kobuki.standby_slot``).

One watcher thread per CPU (at most two), each pinned to its CPU, so one frozen vCPU
cannot stop the pacer either. Each wakes every two firmware periods, the two a period
apart (so the slot is looked at every period while both CPUs run, every two while one is
frozen), looks at the slot without locking it (a few reads of shared memory) and, only
when the firmware is late, takes it and writes the carried-on packet to the pty (past a
firmware thread stopped while holding it: without it, ``StandbySlot.serve``). Wakes
are what it costs: a Python thread waking 50 times a second costs 0.006 core on the
2-core machine, whatever it does (measured: sleep, getppid, nothing else). It exits when
its parent goes (checked at every wake), so it never keeps a pty open on its own.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

from drivers.kobuki.standby_slot import StandbySlot
from drivers.threads import NamedThread
from drivers.ticker import spread_cpus

__all__ = ["main"]

logger = logging.getLogger(__name__)

_WAKE_PERIODS: Final = 2  # each watcher wakes every this many firmware periods


@dataclass(frozen=True)
class _Pacer:
    slot: StandbySlot
    write: Callable[[bytes], None]
    period_s: float
    parent: int
    sending: threading.Lock  # the watchers of this process: one sends at a time
    done: threading.Event

    def watch(self, cpu: int | None, offset_s: float) -> None:
        if cpu is not None:
            try:
                os.sched_setaffinity(0, {cpu})
            except OSError as exc:
                logger.debug("cannot pin to CPU %d: %s", cpu, exc)
        period_s, slot = _WAKE_PERIODS * self.period_s, self.slot
        next_s = time.monotonic() + offset_s
        while not self.done.is_set():
            now = time.monotonic()
            if next_s > now:
                time.sleep(next_s - now)
                now = time.monotonic()
            next_s = max(next_s + period_s, now + 0.5 * period_s)
            if os.getppid() != self.parent:
                self.done.set()
                return
            if slot.due(now) and self.sending.acquire(blocking=False):
                try:
                    slot.serve(now, self.write)
                finally:
                    self.sending.release()


def _writer(pty_fd: int) -> Callable[[bytes], None]:
    def write(packet: bytes) -> None:
        try:
            os.write(pty_fd, packet)
        except OSError:  # full (non-blocking) or gone: a dropped packet, as the firmware's
            pass

    return write


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m drivers.kobuki.pacer",
        description="Standby pacer of a simulated Kobuki firmware (started by the firmware "
        "itself: drivers/kobuki/standby.py). Writes carried-on feedback packets to the pty "
        "while the firmware is late; exits when its parent does.",
    )
    p.add_argument("--slot-fd", type=int, required=True, help="the shared slot (open fd)")
    p.add_argument("--pty-fd", type=int, required=True, help="the pty's master end (open fd)")
    p.add_argument("--period", type=float, required=True, help="the firmware's period, s")
    p.add_argument("--parent", type=int, required=True, help="exit when this pid is gone")
    args = p.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is for the world; it stops us
    pacer = _Pacer(StandbySlot(args.slot_fd), _writer(args.pty_fd), args.period, args.parent,
                   threading.Lock(), threading.Event())  # fmt: skip
    cpus = spread_cpus(2)
    watchers = [
        NamedThread(target=pacer.watch, args=(cpu, i * args.period),
                    name="kobuki-standby", daemon=True)  # fmt: skip
        for i, cpu in enumerate(cpus)
    ]
    for watcher in watchers:
        watcher.start()
    with pacer.slot.locked():
        pacer.slot.set_ready(True)
    while not pacer.done.wait(1.0):
        pass
    for watcher in watchers:
        watcher.join(timeout=1.0)
    pacer.slot.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
