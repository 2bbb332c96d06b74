"""CPU use of processes and of their threads, from /proc (Linux), over a window of time.

``take(pids)`` reads each process's per-thread user+system ticks and voluntary context
switches; ``between(a, b)`` turns two snapshots into cores used (1.0 = one core busy) and
wakes a second per process and per thread name. A voluntary switch is the thread giving up
its core to wait (a sleep, a read with nothing to read, the GIL held by another thread), so
each one is followed by a wake: on a host that charges for coming back from a sleep
(``qbotd.bench.host``), a thread's CPU is about its wakes times that price. Threads are
grouped by the OS name ``drivers.threads.NamedThread`` gives them (zenoh's own threads keep
theirs), so a profile reads "kobuki-rx 0.012" rather than a thread id.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ProcessCpu", "Snapshot", "ThreadCpu", "between", "children_of", "cmdline", "take"]

_CLOCK_TICKS_HZ = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


@dataclass(frozen=True, slots=True)
class ThreadCpu:
    """The threads of one name in one process: cores used, wakes a second, how many threads."""

    name: str
    cores: float
    threads: int
    wakes_hz: float = 0.0


@dataclass(frozen=True, slots=True)
class ProcessCpu:
    """One process over the window: cores used and wakes a second (all threads), per thread
    name (busiest first)."""

    label: str
    pid: int
    cores: float
    threads: tuple[ThreadCpu, ...]
    wakes_hz: float = 0.0


@dataclass(frozen=True, slots=True)
class Snapshot:
    """Per process label: pid and {tid: (thread name, cpu ticks, voluntary switches)}; at
    monotonic time taken_s."""

    taken_s: float
    processes: Mapping[str, tuple[int, Mapping[int, tuple[str, int, int]]]]


def _voluntary_switches(status: str) -> int:
    for line in status.splitlines():
        if line.startswith("voluntary_ctxt_switches:"):
            return int(line.split()[1])
    return 0


def _threads(pid: int) -> dict[int, tuple[str, int, int]]:
    out: dict[int, tuple[str, int, int]] = {}
    task = Path(f"/proc/{pid}/task")
    try:
        tids = [int(name) for name in os.listdir(task)]
    except OSError:
        return out
    for tid in tids:
        try:
            stat = (task / str(tid) / "stat").read_text()
            status = (task / str(tid) / "status").read_text()
        except OSError:
            continue  # the thread ended between listing and reading
        # The main thread carries the process's name; call it what it is.
        name = "main" if tid == pid else stat[stat.index("(") + 1 : stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2 :].split()
        ticks = int(fields[11]) + int(fields[12])  # utime + stime
        out[tid] = (name, ticks, _voluntary_switches(status))
    return out


def take(pids: Mapping[str, int]) -> Snapshot:
    """Read every thread of every process now."""
    return Snapshot(time.monotonic(), {label: (pid, _threads(pid)) for label, pid in pids.items()})


def between(first: Snapshot, second: Snapshot) -> list[ProcessCpu]:
    """Cores used and wakes a second from ``first`` to ``second``, per process (threads that
    ended are lost; a thread that began in between counts from its start)."""
    span_s = max(second.taken_s - first.taken_s, 1e-9)
    scale = 1.0 / (_CLOCK_TICKS_HZ * span_s)
    result: list[ProcessCpu] = []
    for label, (pid, before) in first.processes.items():
        after = second.processes.get(label, (pid, {}))[1]
        by_name: dict[str, list[float]] = {}
        for tid, (name, ticks, switches) in after.items():
            _, ticks0, switches0 = before.get(tid, (name, 0, 0))
            entry = by_name.setdefault(name, [0.0, 0.0, 0.0])
            entry[0] += (ticks - ticks0) * scale
            entry[1] += 1
            entry[2] += (switches - switches0) / span_s
        threads = tuple(
            sorted(
                (ThreadCpu(name, cpu, int(n), wakes) for name, (cpu, n, wakes) in by_name.items()),
                key=lambda t: -t.cores,
            )
        )
        cores, wakes_hz = sum(t.cores for t in threads), sum(t.wakes_hz for t in threads)
        result.append(ProcessCpu(label, pid, cores, threads, wakes_hz))
    return result


def children_of(pid: int) -> list[int]:
    """Direct children of a process (Linux /proc/PID/task/*/children)."""
    out: list[int] = []
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            try:
                out += [
                    int(c) for c in Path(f"/proc/{pid}/task/{tid}/children").read_text().split()
                ]
            except OSError:
                continue
    except OSError:
        pass
    return out


def cmdline(pid: int) -> bytes:
    """A process's argv as /proc holds it (NUL-separated, ending in NUL); b"" once it is gone,
    and for a moment just after its exec (poll for it, as ``qbotd.bench.job`` does)."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""
