"""Recordings on real .rrd files: complete runs verify, 500 Hz keeps up, SIGKILL loses at most
the flush period (the child records the way the daemon does, through RunRecordings)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rerun.chunk

from qbotd.recording import Recorder, RecordingError, has_footer, repair_rrd, verify_rrd
from qbotd.runtime.records import Event
from tests.recording.support import circle
from tests.telemetry.ticks import make_tick

REPO = Path(__file__).resolve().parents[2]  # the child runs as tests.recording.record_child



def ticks_in(path: Path) -> dict[str, list[int]]:
    """Tick sequence numbers per entity, read back with rerun's own reader."""
    out: dict[str, list[int]] = {}
    for chunk in rerun.chunk.RrdReader(path).stream():
        if "tick" in chunk.timeline_names:
            seqs = chunk.to_record_batch().column("tick").to_pylist()
            out.setdefault(str(chunk.entity_path), []).extend(seqs)
    return out


def rerun_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rerun", *args], capture_output=True, text=True, timeout=60
    )


@pytest.mark.timing  # timing: a 500 Hz real-time feed, no drop, each hand-over < 50 ms
def test_completed_run_verifies_and_holds_everything(tmp_path: Path) -> None:
    path = tmp_path / "run.rrd"
    recorder = Recorder(path)
    recorder.start(circle())
    worst = 0.0
    t0 = time.monotonic()
    for seq in range(1000):  # 2 s at 500 Hz, in real time
        rec = make_tick(seq, dt_s=0.002)
        start = time.perf_counter()
        recorder.record_tick(rec)
        if seq % 250 == 0:
            recorder.record_event(Event(kind="mode", stamp_s=rec.stamp_s, detail="x", t_s=rec.t_s))
        worst = max(worst, time.perf_counter() - start)
        time.sleep(max(0.0, t0 + (seq + 1) * 0.002 - time.monotonic()))
    recorder.close()
    counters = recorder.counters()
    assert counters.dropped == 0 and counters.written_ticks == 1000 and counters.written_events == 4
    assert recorder.failure is None and worst < 0.05
    assert has_footer(path)
    ok, message = verify_rrd(path)
    assert ok, message
    seqs = ticks_in(path)
    for entity in ("/xy/actual", "/xy/robot", "/error/ex", "/u/omega", "/gains/k_v_x",
                   "/timing/lateness_s"):  # fmt: skip
        assert sorted(seqs[entity]) == list(range(1000)), entity
    reader = rerun.chunk.RrdReader(path)
    assert reader.blueprints(), "the blueprint must be in the file"
    printed = rerun_cli("rrd", "print", str(path)).stdout
    assert "/xy/reference" in printed and "/events" in printed


@pytest.mark.timing  # timing: the hand-over of a burst within 2 s
def test_keeps_up_with_a_burst(tmp_path: Path) -> None:
    path = tmp_path / "burst.rrd"
    with Recorder(path) as recorder:
        recorder.start(circle())
        t0 = time.perf_counter()
        for seq in range(5000):  # 10 s of 500 Hz records handed over at once
            recorder.record_tick(make_tick(seq, dt_s=0.002))
        handed_s = time.perf_counter() - t0
    assert recorder.counters().written_ticks == 5000 and recorder.counters().dropped == 0
    assert handed_s < 2.0
    assert verify_rrd(path)[0]


def test_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(RecordingError):
        Recorder(None)
    with pytest.raises(RecordingError):
        Recorder(tmp_path / "x.rrd", flush_period_s=6.0)
    with pytest.raises(RecordingError):
        Recorder(tmp_path / "x.rrd").start(np.zeros((3, 3)))


def run_and_kill(
    path: Path, period_s: float, run_s: float
) -> tuple[float, list[tuple[int, float]]]:
    """Start the child recording to ``path`` with ``period_s``, SIGKILL it ``run_s`` after it
    is ready; returns the kill's monotonic time and every (seq, stamp) it handed over."""
    child = subprocess.Popen(
        [sys.executable, "-m", "tests.recording.record_child", str(path), str(period_s)],
        stdout=subprocess.PIPE, text=True, cwd=REPO,
    )
    assert child.stdout is not None
    try:
        assert child.stdout.readline().strip() == "ready"
        seen: list[str] = []
        deadline = time.monotonic() + run_s
        while time.monotonic() < deadline and len(seen) < 10_000:
            seen.append(child.stdout.readline())
        os.kill(child.pid, signal.SIGKILL)
        kill_stamp = time.monotonic()
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
    rest = child.stdout.read().splitlines()
    child.stdout.close()
    lines = [line.split() for line in [*seen, *rest] if line.startswith("seq ")]
    return kill_stamp, [(int(seq), float(stamp)) for _, seq, stamp in lines]


# Beyond the flush period, the last batch's send and flush (3 ms idle, up to ~100 ms seen at
# load 7 on the 2-core machine) and the child's own scheduling: 0.25 s covers both.
WRITE_MARGIN_S = 0.25


@pytest.mark.timing  # timing: the loss bound is wall-clock (flush period vs the kill)
@pytest.mark.parametrize("period_s", [0.5, 0.2])
def test_sigkill_keeps_everything_but_the_last_flush_period(
    tmp_path: Path, period_s: float
) -> None:
    path = tmp_path / "killed.rrd"
    kill_stamp, handed = run_and_kill(path, period_s, 2.5)
    # every tick handed to the recordings a flush period (and the margin) before the kill
    must_have = max(seq for seq, stamp in handed if stamp <= kill_stamp - period_s - WRITE_MARGIN_S)
    assert must_have >= 100
    assert not has_footer(path)
    printed = rerun_cli("rrd", "print", str(path))
    assert printed.returncode == 0, printed.stderr

    repaired = repair_rrd(path)
    assert repaired == path and path.with_name("killed.rrd.truncated").is_file()
    ok, message = verify_rrd(path)
    assert ok, message
    seqs = ticks_in(path)["/error/ex"]
    print(f"kill: last tick handed over {handed[-1][0]}, recovered up to {max(seqs)}")
    assert max(seqs) >= must_have, (max(seqs), must_have)
    assert sorted(seqs) == list(range(max(seqs) + 1))


@pytest.mark.timing  # timing: which ticks made it depends on when the flushes fell
def test_a_longer_flush_period_loses_more(tmp_path: Path) -> None:
    # flushes at ~2 s and ~4 s after the start; killed at ~3 s: the last ~1 s is not there
    path = tmp_path / "slow.rrd"
    kill_stamp, handed = run_and_kill(path, 2.0, 3.0)
    repair_rrd(path)
    recovered = max(ticks_in(path)["/error/ex"])
    lost_s = kill_stamp - dict(handed)[recovered]
    assert lost_s > 0.5, lost_s  # a 0.5 s period keeps all but the last 0.75 s (test above)


def test_repair_cli(tmp_path: Path) -> None:
    path = tmp_path / "cut.rrd"
    with Recorder(path) as recorder:
        recorder.start(circle())
        for seq in range(300):
            recorder.record_tick(make_tick(seq))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])  # cut mid-file, mid-chunk
    assert not verify_rrd(path)[0]
    done = subprocess.run(
        [sys.executable, "-m", "qbotd.recording", "repair", str(tmp_path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "repaired" in done.stdout and verify_rrd(path)[0]
    garbage = tmp_path / "garbage.rrd"
    garbage.write_bytes(b"not a recording")
    done = subprocess.run(
        [sys.executable, "-m", "qbotd.recording", "repair", str(garbage)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 1 and "error:" in done.stderr and "Traceback" not in done.stderr
