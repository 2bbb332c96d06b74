"""RunRecordings, the daemon's recorder, on real .rrd files: every [recording] key has its
effect (flush period, buffer bound, compaction), the next run's file is opened while idle,
and a recording holds at most 600 bytes a tick."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rerun.chunk

from qbotd.config import parse_config
from qbotd.config.errors import ConfigError
from qbotd.config.outputs import RecordingSection
from qbotd.recording import has_footer, verify_rrd
from qbotd.recording.bench import bench_ticks, recording_bytes
from qbotd.recording.paths import PENDING_SUFFIX
from qbotd.recording.run import RunRecordings
from qbotd.runtime.records import Event, TickRecord
from tests.recording.support import circle, wait_until


def chunks_and_ticks(path: Path, entity: str = "/error/ex") -> tuple[int, list[int]]:
    """How many chunks hold ``entity``'s per-tick data, and its tick numbers."""
    chunks, seqs = 0, []
    for chunk in rerun.chunk.RrdReader(path).stream():
        if "tick" in chunk.timeline_names and str(chunk.entity_path) == entity:
            chunks += 1
            seqs.extend(chunk.to_record_batch().column("tick").to_pylist())
    return chunks, seqs


def started(tmp_path: Path, settings: RecordingSection) -> tuple[RunRecordings, Path]:
    path = tmp_path / "run.rrd"
    recordings = RunRecordings(directory=tmp_path, path=path, nominal_path=circle,
                               settings=settings)  # fmt: skip
    recordings.record_event(Event("starting", time.monotonic(), "run"))
    assert wait_until(lambda: recordings.state.state == "recording", 10.0)
    return recordings, path


def finish(recordings: RunRecordings) -> None:
    recordings.record_event(Event("finished", time.monotonic(), "done"))
    recordings.close()


def feed(recordings: RunRecordings, ticks: list[TickRecord], burst: int, pause_s: float) -> None:
    for i in range(0, len(ticks), burst):
        for rec in ticks[i : i + burst]:
            recordings.record_tick(rec)
        time.sleep(pause_s)


def test_the_keys_are_checked() -> None:
    for key, value in (("flush_period_s", 0.01), ("flush_period_s", 6.0),
                       ("buffer_records", 10), ("buffer_records", 2**21)):  # fmt: skip
        with pytest.raises(ConfigError, match=f"recording.{key}"):
            parse_config({"recording": {key: value}})
    config = parse_config({"recording": {"flush_period_s": 2.0, "buffer_records": 300}})
    assert config.recording.flush_period_s == 2.0 and config.recording.buffer_records == 300


def test_a_full_buffer_drops_the_oldest_and_counts_them(tmp_path: Path) -> None:
    # a 5 s period: the 1000 ticks arrive between two wake-ups, the buffer holds 256
    recordings, path = started(tmp_path, RecordingSection(flush_period_s=5.0, buffer_records=256))
    for rec in bench_ticks(1000):
        recordings.record_tick(rec)
    assert recordings.state.dropped == 1000 - 256
    assert recordings.state.to_dict()["dropped"] == recordings.state.dropped  # the status
    finish(recordings)
    (result,) = recordings.results
    assert result.path == path and result.dropped == 745  # the end's event pushed one more out
    _, seqs = chunks_and_ticks(path)
    assert sorted(seqs) == list(range(745, 1000))  # the newest kept, in order


@pytest.mark.timing  # timing: how many periods fit in the ~1.2 s of feeding
@pytest.mark.parametrize(("period_s", "least", "most"), [(0.5, 2, 5), (0.1, 8, 16)])
def test_one_write_per_flush_period(tmp_path: Path, period_s: float, least: int, most: int) -> None:
    recordings, path = started(tmp_path, RecordingSection(flush_period_s=period_s, compact=False))
    feed(recordings, bench_ticks(120), burst=1, pause_s=0.01)  # 1.2 s at 100 Hz
    finish(recordings)
    chunks, seqs = chunks_and_ticks(path)
    # one chunk per entity per write: one per period (plus the end's), not one per tick
    # (1.2/0.1 = 12 periods: 11 to 13 seen at load 7, bounds leave room both ways)
    assert least <= chunks <= most, chunks
    assert sorted(seqs) == list(range(120))


@pytest.mark.parametrize("compact", [True, False])
def test_compaction_merges_the_batches(tmp_path: Path, compact: bool) -> None:
    recordings, path = started(tmp_path, RecordingSection(flush_period_s=0.05, compact=compact))
    feed(recordings, bench_ticks(600), burst=50, pause_s=0.1)  # a write per burst
    finish(recordings)
    assert has_footer(path)
    ok, message = verify_rrd(path)
    assert ok, message
    chunks, seqs = chunks_and_ticks(path)
    assert sorted(seqs) == list(range(600))
    assert (chunks == 1) if compact else (chunks >= 10), chunks
    assert rerun.chunk.RrdReader(path).blueprints(), "the blueprint must stay in the file"
    assert not list(tmp_path.glob("*.compacting"))


def test_at_most_600_bytes_a_tick() -> None:
    # the daemon's way (50-tick batches, compacted) beside 3be07c8's, on a 27 s run's ticks
    bench = recording_bytes(2700)
    print(bench)
    assert bench.bytes_per_tick <= 600, bench
    assert bench.old_bytes_per_tick >= 2 * bench.bytes_per_tick, bench
    assert bench.live_bytes_per_tick < bench.old_bytes_per_tick, bench


def test_the_next_run_is_opened_while_idle(tmp_path: Path) -> None:
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    stale = tmp_path / f".qbot-next-{dead.stdout.strip()}{PENDING_SUFFIX}"
    stale.write_bytes(b"left by a daemon killed while idle")
    recordings = RunRecordings(directory=tmp_path, nominal_path=circle)
    try:
        assert not stale.exists()  # removed at start-up
        pending = tmp_path / f".qbot-next-{os.getpid()}{PENDING_SUFFIX}"
        assert wait_until(pending.exists, 10.0)  # opened ahead, before any run
        inode = pending.stat().st_ino
        assert not list(tmp_path.glob("*.rrd"))  # not a run: the repair never sees it
        recordings.record_event(Event("starting", time.monotonic(), "run"))
        assert wait_until(lambda: recordings.state.state == "recording", 10.0)
        run = Path(str(recordings.state.path))
        assert run.stat().st_ino == inode  # the start only renamed it
        recordings.record_event(Event("finished", time.monotonic(), "done"))
        assert wait_until(lambda: recordings.state.state == "recorded", 10.0)
        assert wait_until(pending.exists, 10.0)  # and the next one is open again
    finally:
        recordings.close()
    assert not pending.exists()  # closing removes the unused one
    assert [r.path for r in recordings.results] == [run] and has_footer(run)
