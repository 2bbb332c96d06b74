"""qbotd.bench.proccpu: per-process and per-thread CPU and wakes of a real child process, by
thread name."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from qbotd.bench import proccpu

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux")

_CHILD = """
import sys, threading, time
from drivers.threads import NamedThread
def burn():
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        pass
NamedThread(target=burn, name="burner", daemon=True).start()
def idle():
    time.sleep(20.0)
NamedThread(target=idle, name="sleeper", daemon=True).start()
def tick():
    for _ in range(2000):
        time.sleep(0.01)
NamedThread(target=tick, name="ticker", daemon=True).start()
print("up", flush=True)
sys.stdin.read()
"""


@pytest.mark.timing
def test_a_busy_named_thread_shows_up_by_name() -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == b"up"
        first = proccpu.take({"child": child.pid})
        time.sleep(1.0)
        (cpu,) = proccpu.between(first, proccpu.take({"child": child.pid}))
    finally:
        child.kill()
        child.wait()
    by_name = {t.name: t.cores for t in cpu.threads}
    wakes = {t.name: t.wakes_hz for t in cpu.threads}
    # Generous: one spinning thread holds the GIL nearly all the time; seen 0.93-1.0 alone,
    # 0.5 beside two parallel test workers on 2 cores.
    assert by_name["burner"] > 0.2
    assert by_name["sleeper"] < 0.05
    assert cpu.cores == pytest.approx(sum(by_name.values()))
    # a voluntary switch a sleep (100 a second for the 10 ms sleeper, fewer when starved),
    # and one more for each wait for the GIL the burner holds (seen 181 a second); none
    # for the one long sleep
    assert 30.0 < wakes["ticker"] < 300.0
    assert wakes["sleeper"] < 5.0
    assert cpu.wakes_hz == pytest.approx(sum(wakes.values()))
    assert cpu.label == "child" and cpu.pid == child.pid


def test_children_are_found_and_a_vanished_process_reads_empty() -> None:
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(5)"])
    try:
        assert child.pid in proccpu.children_of(os.getpid())
        # Popen can return before the kernel has set the new program's argv (exec's last
        # step): /proc/PID/cmdline reads empty for that moment, so wait for it (bounded).
        want, deadline = b"\0-c\0import time; time.sleep(5)\0", time.monotonic() + 5.0
        while want not in proccpu.cmdline(child.pid) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert want in proccpu.cmdline(child.pid)
    finally:
        child.kill()
        child.wait()
    snap = proccpu.take({"gone": child.pid})
    assert snap.processes["gone"] == (child.pid, {})
    assert proccpu.children_of(child.pid) == []
    assert proccpu.cmdline(child.pid) == b""
