"""Real-time setup when permitted: SCHED_FIFO, CPU affinity, mlockall, timer slack, gc freeze.

Each step is tried on its own; a refusal (no privilege, no such CPU, an unsupported
platform) is a logged warning and a note in the returned report, never an exception.

Garbage collector policy (``prepare_gc``): freeze, do not disable, by default. After
``gc.freeze()`` everything built at start-up (modules, tables, drivers) sits in a permanent
generation the collector never scans again, so a collection only walks objects made since,
which on the loop's allocation pattern (a few small frozen dataclasses per tick, freed by
reference counting) costs tens of microseconds. Disabling the collector would remove even
that, but any reference cycle made per tick (an exception caught with its traceback, a
closure referring to itself) would then leak for the life of a 24/7 daemon; ``qbotd.bench.loop``
measures the pauses so the choice can be revisited. ``disable=True`` is there for runs where
the caller collects at its own safe points with ``collect_young()``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import os
import resource
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Final

__all__ = [
    "GcReport",
    "RtReport",
    "apply_realtime",
    "collect_young",
    "lock_memory",
    "prepare_gc",
    "set_affinity",
    "set_fifo_priority",
    "set_timer_slack",
]

logger = logging.getLogger(__name__)

MCL_CURRENT: Final = 1
MCL_FUTURE: Final = 2
PR_SET_TIMERSLACK: Final = 29
PR_GET_TIMERSLACK: Final = 30
CAP_IPC_LOCK: Final = 14


@dataclass(frozen=True, slots=True)
class RtReport:
    """What ``apply_realtime`` managed to apply.

    fifo_priority: the SCHED_FIFO priority now in force, or None (policy unchanged).
    cpus: the CPU set the process is now pinned to, or None (unchanged).
    memory_locked: "current+future", "current" or "" (nothing locked).
    timer_slack_ns: the thread's timer slack after the call, or None if unknown.
    warnings: one sentence per step that was requested and refused.
    """

    fifo_priority: int | None
    cpus: tuple[int, ...] | None
    memory_locked: str
    timer_slack_ns: int | None
    warnings: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class GcReport:
    """What ``prepare_gc`` did: objects moved to the permanent generation, and whether
    automatic collection is now off."""

    frozen_objects: int
    disabled: bool


def _libc() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name, use_errno=True)
    except OSError:
        return None


def _has_capability(bit: int) -> bool:
    """Whether the process has capability ``bit`` in its effective set (Linux /proc)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("CapEff:"):
                    return bool(int(line.split()[1], 16) >> bit & 1)
    except (OSError, ValueError):
        pass
    return False


def _warn(warnings: list[str], message: str) -> None:
    logger.warning("real-time setup: %s", message)
    warnings.append(message)


def set_fifo_priority(priority: int, warnings: list[str]) -> int | None:
    """Switch the calling process to SCHED_FIFO at ``priority``; the priority, or None."""
    if not hasattr(os, "sched_setscheduler"):
        _warn(warnings, "SCHED_FIFO unavailable on this platform")
        return None
    low = os.sched_get_priority_min(os.SCHED_FIFO)
    high = os.sched_get_priority_max(os.SCHED_FIFO)
    if not low <= priority <= high:
        _warn(warnings, f"SCHED_FIFO priority {priority} outside [{low}, {high}]; not applied")
        return None
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        _warn(
            warnings,
            f"SCHED_FIFO priority {priority} refused ({exc.strerror}); "
            "grant LimitRTPRIO= or CAP_SYS_NICE",
        )
        return None
    return priority


def set_affinity(cpus: Iterable[int], warnings: list[str]) -> tuple[int, ...] | None:
    """Pin the calling process to ``cpus``; the CPU set now in force, or None."""
    wanted = tuple(sorted(set(cpus)))
    if not hasattr(os, "sched_setaffinity"):
        _warn(warnings, "CPU affinity unavailable on this platform")
        return None
    try:
        os.sched_setaffinity(0, wanted)
    except (OSError, ValueError) as exc:
        _warn(warnings, f"CPU affinity {list(wanted)} refused ({exc})")
        return None
    return tuple(sorted(os.sched_getaffinity(0)))


def lock_memory(warnings: list[str]) -> str:
    """mlockall: "current+future" when the memlock limit allows, else "current", else "".

    MCL_FUTURE under a finite RLIMIT_MEMLOCK would make later allocations fail (numpy
    arrays, zenoh buffers) once the limit is reached, so it is only asked for when the
    limit is unlimited or the process holds CAP_IPC_LOCK (which bypasses it).
    """
    libc = _libc()
    if libc is None or not hasattr(libc, "mlockall"):
        _warn(warnings, "mlockall unavailable (no libc)")
        return ""
    soft, _hard = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    unlimited = soft == resource.RLIM_INFINITY or _has_capability(CAP_IPC_LOCK)
    flags = MCL_CURRENT | MCL_FUTURE if unlimited else MCL_CURRENT
    if libc.mlockall(ctypes.c_int(flags)) != 0:
        err = ctypes.get_errno()
        _warn(warnings, f"mlockall refused ({os.strerror(err)}); grant LimitMEMLOCK=infinity")
        return ""
    if not unlimited:
        _warn(warnings, f"memory locked without MCL_FUTURE (RLIMIT_MEMLOCK is {soft} bytes)")
        return "current"
    return "current+future"


def set_timer_slack(slack_ns: int, warnings: list[str]) -> int | None:
    """Set this thread's timer slack (Linux prctl; the default 50 us adds to every sleep).

    Needs no privilege. Returns the slack now in force, or None where prctl is missing.
    SCHED_FIFO threads ignore slack altogether.
    """
    libc = _libc()
    if libc is None or not hasattr(libc, "prctl"):
        _warn(warnings, "timer slack unavailable (no prctl)")
        return None
    if libc.prctl(PR_SET_TIMERSLACK, ctypes.c_ulong(slack_ns), 0, 0, 0) != 0:
        _warn(warnings, f"timer slack {slack_ns} ns refused ({os.strerror(ctypes.get_errno())})")
    current = libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)
    return int(current) if current >= 0 else None


def apply_realtime(
    *,
    fifo_priority: int | None = None,
    cpus: Iterable[int] | None = None,
    lock_all_memory: bool = False,
    timer_slack_ns: int | None = None,
) -> RtReport:
    """Apply the requested steps to the calling process; None/False leaves a step out.

    Call it on the thread that will run the loop: policy and timer slack are per thread on
    Linux (scheduler changes made here are inherited by threads created afterwards).
    """
    warnings: list[str] = []
    slack = set_timer_slack(timer_slack_ns, warnings) if timer_slack_ns is not None else None
    applied_cpus = set_affinity(cpus, warnings) if cpus is not None else None
    locked = lock_memory(warnings) if lock_all_memory else ""
    priority = set_fifo_priority(fifo_priority, warnings) if fifo_priority is not None else None
    report = RtReport(priority, applied_cpus, locked, slack, tuple(warnings))
    logger.info(
        "real-time setup: fifo=%s cpus=%s mlock=%s slack_ns=%s",
        priority,
        applied_cpus,
        locked or "no",
        slack,
    )
    return report


def prepare_gc(*, disable: bool = False) -> GcReport:
    """Collect the young generations, then freeze everything alive into the permanent one.

    Call after start-up (drivers open, table loaded) and before the loop runs. With
    ``disable`` automatic collection is also switched off; the caller must then call
    ``collect_young()`` at safe points (between runs) and ``gc.enable()`` at shutdown.

    No full collection: it holds the GIL from start to end, and by now the drivers'
    reception threads are live. With numpy, zenoh and rerun loaded (about 90 000 tracked
    objects) one took 75 to 110 ms of CPU, 0.3 to 0.8 s of wall time on a 2-core machine
    under load, and every daemon started beside others faulted on "base feedback silent"
    at its first tick. The young generations take under a millisecond; the start-up
    garbage already in the oldest generation (a few hundred objects) is frozen with the
    rest, a bounded one-off cost.
    """
    gc.collect(1)  # generations 0 and 1 only
    gc.freeze()
    if disable:
        gc.disable()
    return GcReport(frozen_objects=gc.get_freeze_count(), disabled=disable)


def collect_young() -> int:
    """Collect generation 0 only (cheap); returns the objects collected."""
    return gc.collect(0)
