"""A full disk under a real ``qbotd run``: the run that cannot be recorded says so (an ERROR
log, a ``recording_failed`` event, the status), the loop carries on, what was written stays
repairable, and the next run, once there is room again, records.

The disk is an 8 MiB tmpfs mounted for the test (CI runs as root); where mount is not
permitted, RLIMIT_FSIZE set on the daemon from outside makes its writes fail instead
(``tests/system/smalldisk.py``).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgpack
import pytest
import rerun.chunk

from qbotd.recording import has_footer, repair_rrd, verify_rrd
from tests.system.conftest import (
    ROBOT,
    Spawn,
    client_when_up,
    free_port,
    plant_config,
    sim_args,
    wait_status,
)
from tests.system.smalldisk import FsizeDisk, TmpfsDisk, open_disk

pytestmark = pytest.mark.system

# Room left for the first run: its header, blueprint and reference path (~56 KiB) and a
# batch or two of ticks fit, its 2 s of ticks do not (a run writes ~85 KiB/s while it
# records: a batch of columns, ~43 KiB, every 0.5 s).
HEADROOM = 128 * 1024


@pytest.fixture(params=["tmpfs", "fsize"])
def disk(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[TmpfsDisk | FsizeDisk]:
    try:
        small = open_disk(request.param, tmp_path / "disk", headroom=HEADROOM)
    except PermissionError as exc:
        pytest.skip(f"{exc}; the fsize variant covers this machine")
    try:
        yield small
    finally:
        small.close()  # unmounts even when the test failed


class Events:
    """The robot's events, from its own subscription (zenoh thread appends, test reads)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._events: list[dict[str, Any]] = []

    def on_payload(self, payload: bytes) -> None:
        with self._lock:
            self._events.append(msgpack.unpackb(payload, raw=False))

    def kinds(self) -> list[str]:
        with self._lock:
            return [e["kind"] for e in self._events]

    def of(self, kind: str) -> list[dict[str, Any]]:
        with self._lock:
            return [e for e in self._events if e["kind"] == kind]


def ticks_in(path: Path) -> int:
    seqs: set[int] = set()
    for chunk in rerun.chunk.RrdReader(path).stream():
        if "tick" in chunk.timeline_names and str(chunk.entity_path) == "/timing/lateness_s":
            seqs.update(chunk.to_record_batch().column("tick").to_pylist())
    return len(seqs)


def test_a_full_disk_is_reported_and_the_next_run_records(
    spawn: Spawn, tmp_path: Path, disk: TmpfsDisk | FsizeDisk
) -> None:
    port = free_port()
    config = plant_config(tmp_path, port, max_duration_s=2.0, recordings=str(disk.path))
    daemon = spawn("run", "--config", str(config), name=f"full-{disk.kind}")
    events = Events()
    with client_when_up(port, timeout_s=3.0) as c:
        subscriber = c.subscribe(f"qbot/{ROBOT}/event", events.on_payload)
        status = wait_status(c, lambda s: s["mode"] == "idle", 30.0)
        assert status["recording"]["state"] == "waiting"

        disk.fill(daemon.proc.pid)
        assert c.command(ROBOT, "start").ok
        failed = wait_status(c, lambda s: s["recording"]["state"] == "failed", 20.0)
        assert failed["mode"] in ("starting", "running", "finished"), failed["mode"]
        first = Path(failed["recording"]["path"])
        assert "run 1 is not recorded" in failed["recording"]["error"]
        done = wait_status(c, lambda s: s["mode"] == "finished", 20.0)  # the loop carried on
        assert done["recording"]["state"] == "failed"

        disk.free(daemon.proc.pid)
        assert c.command(ROBOT, "start").ok
        wait_status(c, lambda s: s["runs"] == 2 and s["mode"] == "finished", 20.0)
        recorded = wait_status(c, lambda s: s["recording"]["state"] != "recording", 10.0)
        subscriber.undeclare()
    assert recorded["recording"]["state"] == "recorded", recorded
    second = Path(recorded["recording"]["path"])
    assert second != first and has_footer(second)
    ok, message = verify_rrd(second)
    assert ok, message
    assert ticks_in(second) >= 180  # 2 s at 100 Hz

    reported = events.of("recording_failed")
    assert len(reported) == 1 and str(first) in reported[0]["detail"], events.kinds()
    daemon.signal_group(signal.SIGTERM)
    assert daemon.wait(10.0) == 0
    log = daemon.stderr()
    assert "ERROR" in log and "run 1 is not recorded" in log, log[-2000:]

    # what the full disk let through is still there, and repairable
    assert not has_footer(first)
    repair_rrd(first)
    assert 0 < ticks_in(first) < 180


def test_qbotd_sim_on_a_full_disk_says_its_run_is_not_recorded(
    spawn: Spawn, tmp_path: Path, disk: TmpfsDisk | FsizeDisk
) -> None:
    path = disk.path / "run.rrd"
    if isinstance(disk, TmpfsDisk):
        disk.fill(0)
    sim = spawn(*sim_args(tmp_path, None, 3.0, "--record", str(path)), name=f"sim-{disk.kind}")
    if isinstance(disk, FsizeDisk):
        disk.fill(sim.proc.pid)  # before its run starts: the world simulator comes up first
    summary = sim.summary()
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"])
    assert summary["recording"] is None
    assert str(path) in summary["recording_error"], summary["recording_error"]
    assert "run 1 is not recorded" in sim.stderr()
