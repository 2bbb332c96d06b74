"""What this machine charges for Python that sleeps between its work: the yardstick that
the job's CPU figures are read against (``qbotd bench``, section "host").

Four figures, measured on this process's calling thread (the woken thread's with a sending
child):

- **cold factor**: one fixed piece of pure-Python work (a few hundred bytecodes over
  dicts, floats and ``struct``), timed on the thread's CPU clock back to back, and once
  after each sleep to a 10 ms deadline, as a 100 Hz loop runs it. Their ratio of medians
  is what coming back from a sleep costs here: caches and translation buffers refilled
  after another tenant (or the hypervisor) had the core. On the 2-core VM this project is
  built on it was 6 to 7 (35 to 53 us back to back, 234 to 325 us after a sleep), and the
  daemon's tick 20 times (30 us against 600 us): the same code, run at 100 Hz, costs
  several times its back-to-back price.
- **after a spin**: the same work after spinning (not sleeping) to each 10 ms deadline, so
  the thread never leaves its CPU. Where it costs as much as after a sleep, the cold cost
  is the host's alone, a matter of time passing: no way of waiting (spinning, pinning,
  idle states, fewer context switches) can spare a 100 Hz loop from it. On that VM, at
  issue 10's tenth stop: 165 to 206 us after the spin, 198 to 202 after the sleep, 76 to
  85 back to back (deploy/PERFORMANCE.md, "Tenth stop").
- **idle thread**: the CPU of a thread that only sleeps to 100 Hz deadlines (no work): the
  floor every periodic thread pays. 0.013 to 0.016 core on that VM (C: about 0.007).
- **woken thread**: the CPU of a thread blocked in ``recv`` that another process's
  datagrams wake 100 times a second (no work): what a wake by an event costs, as the
  NatNet and Kobuki readers are woken. On that VM, three runs: 0.007 to 0.009 core,
  against 0.012 to 0.013 for the timer's wake in the same runs. A plain script that
  drained a socket from a 100 Hz timer loop instead of blocking on it cost 0.020 to 0.025
  core against 0.007 to 0.010 blocked (three runs each way): the wake from a timer, out of
  an idle virtual CPU, is the dear one, and work moved into it (reading NatNet in the
  loop's tick, README "Performance") costs more there, not less.

None is a property of qbotd; all move with the host from minute to minute, so the
report measures them in the same run as the job's CPU.
"""

from __future__ import annotations

import math
import socket
import statistics
import struct
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Final

__all__ = ["HostFigures", "host_figures"]

PERIOD_S: Final = 0.01
_PAIR: Final = struct.Struct("<d")


def _work() -> int:
    table: dict[int, float] = {}
    for i in range(40):
        table[i] = math.sin(i) * 2.0 + _PAIR.unpack(_PAIR.pack(float(i)))[0]
    return len(repr(table))


@dataclass(frozen=True, slots=True)
class HostFigures:
    """Medians of one piece of work's thread CPU, s; the idle thread's cores."""

    work_back_to_back_s: float
    work_after_sleep_s: float
    idle_thread_cores: float
    woken_thread_cores: float
    work_after_spin_s: float

    @property
    def wake_cost_s(self) -> float:
        """The idle thread's CPU per wake, s: what a timer's wake costs a thread here."""
        return self.idle_thread_cores * PERIOD_S

    @property
    def event_wake_cost_s(self) -> float:
        """The woken thread's CPU per wake, s: what a wake by another's datagram costs."""
        return self.woken_thread_cores * PERIOD_S

    @property
    def cold_factor(self) -> float:
        """How many times the work costs after a 10 ms sleep."""
        return self.work_after_sleep_s / self.work_back_to_back_s


def _after_waits(count: int, work: bool, *, spin: bool = False) -> tuple[list[float], float]:
    costs: list[float] = []
    deadline_s = time.monotonic()
    cpu0_s = time.thread_time()
    for _ in range(count):
        deadline_s += PERIOD_S
        if spin:
            while time.monotonic() < deadline_s:
                pass
        elif (remaining_s := deadline_s - time.monotonic()) > 0.0:
            time.sleep(remaining_s)
        if work:
            c0_s = time.thread_time()
            _work()
            costs.append(time.thread_time() - c0_s)
    return costs, time.thread_time() - cpu0_s


# The sending process: ``count`` datagrams to the port, on 100 Hz deadlines, then exits.
_SENDER: Final = """
import socket, sys, time
port, count, period = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
deadline = time.monotonic()
for _ in range(count):
    deadline += period
    time.sleep(max(0.0, deadline - time.monotonic()))
    s.sendto(b"w", ("127.0.0.1", port))
"""
_WARM_DATAGRAMS: Final = 20


def _woken_cpu_s(count: int) -> float:
    """This thread's CPU over ``count`` wakes in ``recv``, each by a datagram from another
    process (loopback UDP, sent at 100 Hz)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(2.0)  # a sender that died: socket.timeout (an OSError)
        port = str(sock.getsockname()[1])
        total = str(count + _WARM_DATAGRAMS)
        sender = subprocess.Popen([sys.executable, "-c", _SENDER, port, total, str(PERIOD_S)])
        try:
            for _ in range(_WARM_DATAGRAMS):
                sock.recv(16)
            cpu0_s = time.thread_time()
            for _ in range(count):
                sock.recv(16)
            return time.thread_time() - cpu0_s
        finally:
            sender.kill()
            sender.wait()


def host_figures(wakes: int = 200) -> HostFigures:
    """Measure (about ``3 * wakes * 10 ms`` of wall time, and a CPU spun for a quarter of
    ``wakes`` periods)."""
    for _ in range(50):  # imports, caches, the specialising interpreter
        _work()
    hot: list[float] = []
    for _ in range(wakes):
        c0_s = time.thread_time()
        _work()
        hot.append(time.thread_time() - c0_s)
    cold, _ = _after_waits(wakes, work=True)
    _, idle_cpu_s = _after_waits(wakes, work=False)
    woken_cpu_s = _woken_cpu_s(wakes)
    spun, _ = _after_waits(max(1, wakes // 4), work=True, spin=True)
    return HostFigures(
        work_back_to_back_s=statistics.median(hot),
        work_after_sleep_s=statistics.median(cold),
        idle_thread_cores=idle_cpu_s / (wakes * PERIOD_S),
        woken_thread_cores=woken_cpu_s / (wakes * PERIOD_S),
        work_after_spin_s=statistics.median(spun),
    )
