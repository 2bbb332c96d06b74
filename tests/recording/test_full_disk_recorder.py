"""Recorder and RunRecordings on a real full file system (a small tmpfs; the daemon-level
test in tests/system/test_full_disk.py also covers machines where mount is not permitted).

A full disk ends one recording, loudly, and never the ones after it."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from qbotd.recording import Recorder, RecordingError, has_footer, repair_rrd, verify_rrd
from qbotd.recording.run import RunRecordings
from qbotd.runtime.records import Event
from tests.recording.support import circle, wait_until
from tests.system.smalldisk import TmpfsDisk, open_disk
from tests.telemetry.ticks import make_tick

HEADROOM = 64 * 1024  # the start (~40 KiB) fits, a few hundred ticks do not


@pytest.fixture
def disk(tmp_path: Path) -> Iterator[TmpfsDisk]:
    try:
        small = open_disk("tmpfs", tmp_path / "disk", headroom=HEADROOM)
    except PermissionError as exc:
        pytest.skip(f"{exc}; tests/system/test_full_disk.py covers this machine with RLIMIT_FSIZE")
    assert isinstance(small, TmpfsDisk)
    try:
        yield small
    finally:
        small.close()




def test_a_recorder_on_a_full_disk_fails_loudly_and_releases_everything(
    disk: TmpfsDisk,
) -> None:
    disk.headroom = 0
    disk.fill(0)
    with pytest.raises(RecordingError, match="cannot start recording to .*No space left"):
        Recorder(disk.path / "none.rrd").start(circle(2000))
    assert not (disk.path / "none.rrd").exists()  # no empty file left behind

    disk.free(0)
    disk.headroom = HEADROOM
    disk.fill(0)
    path = disk.path / "cut.rrd"
    recorder = Recorder(path)
    recorder.start(circle(2000))
    for seq in range(2000):  # ~800 KiB once written: far more than the room left
        recorder.record_tick(make_tick(seq))
    assert wait_until(lambda: recorder.failed, 10.0)  # flushed within 0.25 s, failed then
    before = recorder.counters().dropped
    recorder.record_tick(make_tick(2000))  # never blocks, counted as lost
    assert recorder.counters().dropped == before + 1
    started = time.monotonic()
    with pytest.raises(RecordingError, match="writing .*cut.rrd failed"):
        recorder.close()
    assert time.monotonic() - started < 6.0  # bounded even when Rerun's sink is wedged

    disk.free(0)
    assert not has_footer(path)
    repair_rrd(path)  # what was written before the disk filled is still readable
    ok, message = verify_rrd(path)
    assert ok, message


def test_run_recordings_report_a_full_disk_and_record_the_next_run(disk: TmpfsDisk) -> None:
    reported: list[Event] = []
    recordings = RunRecordings(
        directory=disk.path, nominal_path=circle, report=reported.append
    )  # fmt: skip

    def run(first_seq: int, ticks: int) -> None:
        recordings.record_event(Event("starting", time.monotonic(), "run"))
        for seq in range(first_seq, first_seq + ticks):
            recordings.record_tick(make_tick(seq))
            if seq % 100 == 0:
                time.sleep(0.05)  # the manager forwards every 50 ms
        recordings.record_event(Event("finished", time.monotonic(), "done"))

    try:
        assert recordings.state.state == "waiting"
        disk.fill(0)
        run(0, 2000)
        assert wait_until(lambda: recordings.state.state == "failed" and reported, 15.0)
        assert len(reported) == 1 and reported[0].kind == "recording_failed"
        assert "run 1 is not recorded" in reported[0].detail
        assert "bytes free" in reported[0].detail and "repair" in reported[0].detail
        assert recordings.state.error == reported[0].detail

        disk.free(0)
        run(2000, 300)
        assert wait_until(lambda: recordings.state.state == "recorded", 15.0), recordings.state
    finally:
        recordings.close()
    assert len(reported) == 1
    first, second = recordings.results
    assert first.path is None and first.error is not None
    assert second.path is not None and second.error is None and has_footer(second.path)
