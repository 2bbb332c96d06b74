"""Four default ``qbotd sim`` runs at once beside two CPU hogs: all four finish, unless a
base's feedback really stopped for the silence limit (less one feedback period); then at
most one run of the four may stop on a base-silence fault, and only with evidence that is
not the daemon's: its world reported its base's gap, or a process that only sleeps saw
the machine stop that long.

The issue's headline: on a 2-core machine doing other work, runs faulted on "base feedback
silent (limit 100 ms)" and of four started at once none finished. The causes found (by
stamping every feedback packet at the simulated firmware's write and at the driver's
parse) were a full garbage collection holding the GIL for 0.3 to 0.8 s after the drivers
were live, the simulated firmware's feedback waiting on the pty's kernel worker, and CPU:
the recorder's per-call cost (half the daemon's CPU), a thread stepping the plant 500 times
a second, the busy-wait tail. This runs the scenario with the default configuration (limit
100 ms, recording and telemetry on).

On the shared development VM, two CPU hogs make its host throttle one virtual CPU at a
time in ~100 ms slices, about once a second each (a sleeping process sees 100 ms gaps,
/proc/stat counts them as steal), while the other CPU runs on. The simulated firmware's
single thread, asleep on the stalled CPU, then went quiet while the daemon listened on the
other: 0 of 4 runs finished. The firmware now ticks from one thread per CPU
(``drivers/ticker.py``) and 56 of 60 runs finished in fifteen trials with 16 to 42 stalls
each. What remains is a stall of one CPU that catches the simulator's process holding the
GIL: the world reports its base's own gaps between packets on exit
(``drivers/kobuki/firmware_gaps.py``; every such fault seen: 121 to 141 ms of the base's
own), and the firmware now has a standby pacer, a process with its own GIL, that carries
the feedback on while the simulator is stalled (``drivers/kobuki/standby.py``): 40 of 40
runs finished in ten trials. A clean clone's CI later saw one run of four fault at 100 ms
with the machine's stalls all under 0.13 s, beyond what the watcher can tell (it sees only
the CPU it runs on, and a frozen vCPU can also hold the pty's kernel worker or a world
thread inside the slot's hold): hence the evidence rule above, not a stall length.

Each run and each hog is its own session, as separate programs started by a user are (on a
kernel with autogroup scheduling each session is one scheduling group).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.system.conftest import Spawn, endpoint_of, free_port

pytestmark = [pytest.mark.system, pytest.mark.slow, pytest.mark.timing, pytest.mark.alone]

RUNS = 4
HOGS = 2
# A default run is 27 s of trajectory plus start-up; measured 32 to 40 s each with four
# at once beside two hogs on the shared 2-core machine. Generous: three times that.
RUN_TIMEOUT_S = 120.0
# The hogs end by themselves after this even if the test process dies.
HOG_DEADLINE_S = RUN_TIMEOUT_S + 30.0
HOG = "import sys, time\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end: pass\n"


# A process that only sleeps 2 ms at a time and reports every gap between its wakes longer
# than STALL_S. When the host stalls the whole machine (a virtual machine throttled by its
# host shows such gaps, and /proc/stat counts them as steal), every process stops at once,
# this one included: no program can keep a 100 ms deadline through that.
STALL_S = 0.08
# A silence fault is explained by a stop of the base's feedback this long (the default
# 100 ms limit less one 20 ms feedback period, for the pty's delivery).
EVIDENCE_MS = 80.0
# It ends, printing the gaps as one JSON list, when its stdin closes or after argv[1] s.
WATCH = (
    "import json, select, sys, time\n"
    "end = time.monotonic() + float(sys.argv[1]); last = time.monotonic(); gaps = []\n"
    "while time.monotonic() < end and len(gaps) < 10000:\n"
    "    if select.select([sys.stdin], [], [], 0.002)[0]: break\n"
    "    now = time.monotonic()\n"
    "    if now - last > float(sys.argv[2]): gaps.append(round(now - last, 4))\n"
    "    last = now\n"
    "print(json.dumps(gaps), flush=True)\n"
)


@pytest.fixture
def hogs() -> Iterator[list[subprocess.Popen[bytes]]]:
    """Two bounded CPU-bound processes, killed at the end of the test."""
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", HOG, f"{HOG_DEADLINE_S:g}"],
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        for _ in range(HOGS)
    ]
    try:
        yield procs
    finally:
        for proc in procs:
            proc.kill()
            proc.wait(timeout=10.0)


@pytest.mark.timeout(RUN_TIMEOUT_S + 60.0)
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="the scenario is for 2 cores or more")
def test_four_runs_beside_two_cpu_hogs_all_finish(
    spawn: Spawn, hogs: list[subprocess.Popen[bytes]], tmp_path: Path
) -> None:
    assert all(h.poll() is None for h in hogs)
    watch_s = RUN_TIMEOUT_S + 10.0
    watcher = subprocess.Popen(
        [sys.executable, "-c", WATCH, f"{watch_s:g}", f"{STALL_S:g}"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    runs = [
        spawn(
            "sim",
            "--json",
            "--zenoh-listen",
            endpoint_of(free_port()),
            name=f"sim{i}",
            cwd=tmp_path / f"run{i}",
        )  # fmt: skip
        for i in range(RUNS)
    ]
    deadline_s = time.monotonic() + RUN_TIMEOUT_S
    try:
        summaries = [run.summary(max(1.0, deadline_s - time.monotonic())) for run in runs]
    finally:
        stalls = machine_stalls(watcher)
    assert all(h.poll() is None for h in hogs), "a hog ended early: the load was not there"
    ends = [(s["mode"], s["reason"], s["faults"]) for s in summaries]
    finished = [i for i, (mode, _, faults) in enumerate(ends) if mode == "finished" and not faults]
    print(f"machine stalls over {STALL_S} s: {stalls}; ends: {ends}")  # shown with -rA
    for i in range(RUNS):  # the world's own account of its base (gaps, the pacer's packets)
        print(f"run {i}:", *world_lines(runs[i].stderr()), sep="\n  ")
    # Every run finishes, unless its base's feedback really could not arrive for the limit:
    # then (at most one run of the four) it faults on base silence (what such a fault
    # commands the base: tests/hil/test_base_stop.py).
    assert len(finished) >= RUNS - 1, (ends, stalls)
    for i, (mode, reason, _) in enumerate(ends):
        if i in finished:
            continue
        assert mode == "fault" and "silent" in reason, (ends[i], stalls)
        # ... and only with evidence that is not the daemon's: its world saw its base go
        # quiet (a gap of the limit less one feedback period, for the pty's delivery), or a
        # process that only sleeps saw the machine stop that long (the kernel's delivery of
        # the base's bytes, or a shorter gap's, can stop with a frozen vCPU).
        gap_ms = base_gap_ms(runs[i].stderr())
        explained = (gap_ms is not None and gap_ms >= EVIDENCE_MS) or any(
            gap * 1000.0 >= EVIDENCE_MS for gap in stalls
        )
        assert explained, (ends[i], gap_ms, stalls)
    for i in finished:
        assert summaries[i]["settle_time_s"] is not None
    for i in range(RUNS):
        assert list((tmp_path / f"run{i}" / "runs").glob("*.rrd")), f"run {i}: no recording"


def base_gap_ms(stderr: str) -> int | None:
    """The longest gap between the simulated base's packets its world reported, in ms
    (None: it reported none over its threshold)."""
    match = re.search(r"gap\(s\) longer than \d+ ms between packets, the longest (\d+) ms", stderr)
    return int(match.group(1)) if match else None


def world_lines(stderr: str) -> list[str]:
    """What the world said of its simulated base (drivers.sim.world's report on exit) and
    the daemon's fault lines, from a run's stderr."""
    keys = ("simulated base", "fault", "silent")
    return [line for line in stderr.splitlines() if any(k in line for k in keys)][-12:]


def machine_stalls(watcher: subprocess.Popen[bytes]) -> list[float]:
    """End the watcher (close its stdin) and return its gaps longer than STALL_S."""
    try:
        out, _ = watcher.communicate(timeout=10.0)  # closes stdin, then reads the report
    except subprocess.TimeoutExpired:
        watcher.kill()
        out, _ = watcher.communicate()
    text = out.decode().strip()
    return [float(g) for g in json.loads(text)] if text else []
