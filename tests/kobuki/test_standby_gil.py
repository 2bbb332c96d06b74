"""A firmware thread that got the slot's lock back and then waits for its process's GIL,
held by a thread that stopped (a vCPU frozen under it): to the pacer that is a stopped
holder, and it stands in.

Why: in the freezer trials of issue 10 (deploy/SIMULATION.md, "The standby pacer") the
world reported gaps of 140-157 ms whose tick had begun on time. ``fcntl.lockf`` lets the
GIL go while it waits, so the ticker took the slot's lock, then waited for the GIL held by
a frozen thread of its process, before it could write ``held_s``: the pacer saw the lock
held by a holder that had not said when, took it for a live one, and sent nothing. The
firmware now writes ``held_s`` before it asks for the lock.

Here a process of its own holds the slot's lock (so the ticker waits in ``lockf``, the GIL
let go), then this test's thread takes the GIL and keeps it, in C, past the lock's release.
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.firmware import KobukiFirmware
from drivers.plant import DiffDrivePlant, PlantParams
from tests.kobuki.conftest import wait_for

pytestmark = pytest.mark.system

LOCKER = """
import fcntl, sys, time
fd, hold_s = int(sys.argv[1]), float(sys.argv[2])
fcntl.lockf(fd, fcntl.LOCK_EX)
print("locked", flush=True)
time.sleep(hold_s)
fcntl.lockf(fd, fcntl.LOCK_UN)
"""
LOCK_S = 0.06  # the other process's hold: the ticker's next tick waits in lockf
GIL_S = 0.3  # the GIL kept from then on: past the lock's release, inside the 0.3 s cover


def keep_the_gil(seconds: float) -> None:
    """Sleep in C with the GIL held (``ctypes.PyDLL`` keeps it): no thread of this process
    runs Python meanwhile, as when the thread holding it froze."""
    ctypes.PyDLL(None).usleep(int(seconds * 1e6))


# timing: the pacer must get a CPU within tens of ms (as tests/kobuki/test_standby.py)
@pytest.mark.timing
def test_a_ticker_waiting_for_the_gil_with_the_slot_is_stood_in_for(tmp_path: Path) -> None:
    fw = KobukiFirmware(DiffDrivePlant(PlantParams()), link_path=tmp_path / "kobuki", seed=5,
                        standby_s=0.3)  # fmt: skip
    fw.start()
    try:
        base = KobukiBase.from_url(str(tmp_path / "kobuki"))
        try:
            assert base.wait_online(3.0), base.health()
            assert wait_for(lambda: fw.standby.ready, 3.0)
            time.sleep(0.2)
            stolen_before = fw.standby.stolen
            slot_fd = fw.standby.slot.fd
            locker = subprocess.Popen(
                [sys.executable, "-c", LOCKER, str(slot_fd), str(LOCK_S)], pass_fds=(slot_fd,),
                stdout=subprocess.PIPE, text=True,
            )  # fmt: skip
            try:
                assert locker.stdout is not None and locker.stdout.readline() == "locked\n"
                time.sleep(LOCK_S / 2)  # the ticker's next tick is in lockf by now
                keep_the_gil(GIL_S)
                assert locker.wait(timeout=10) == 0
            finally:
                if locker.poll() is None:
                    locker.kill()
            time.sleep(0.15)
            health = base.health()
        finally:
            base.close()
        gaps = fw.packet_gaps()
        stolen = fw.standby.stolen - stolen_before
    finally:
        fw.stop()
    # about one after 30 ms, then one every ~40 ms of the 0.33 s the ticker waited
    assert stolen >= 4, stolen
    assert gaps.longest_s < 0.1, gaps  # the gap log counts the pacer's packets
    assert health.online, health
