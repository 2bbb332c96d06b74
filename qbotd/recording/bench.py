"""Recording benchmark: bytes per tick and writer CPU, the daemon's way beside 3be07c8's.

``python -m qbotd.recording.bench [--ticks N] [--json]`` writes the same N ticks of a
100 Hz run twice, in the same process, one after the other:

- now: what RunRecordings does, one ``Recorder.write`` per flush period (0.5 s: 50 ticks,
  sent as columns, flushed), closed, then compacted (``rerun rrd optimize``);
- before (3be07c8): the old column code (an array per field), 25-tick batches every 0.25 s
  (the old flush interval) each flushed, Rerun's batcher ticking every 0.125 s, no
  compaction. Kept here, small, only to be measured against.

Bytes per tick are the file's size (header, blueprint and reference path included) over N.
CPU is this process's (the writer's calls and Rerun's own threads, which a flush waits
for) per 1000 ticks; the compaction's is the child process's, paid once at the run's end.
The ticks carry the jitter of a real run (timing noise, drifting gains), because the bytes
depend on how well the columns compress.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import random
import resource
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Final

import numpy as np
import rerun as rr

from qbotd.recording.blueprint import TIMELINE, make_blueprint
from qbotd.recording.columns import GAIN_NAMES, log_static
from qbotd.recording.compact import compact_rrd
from qbotd.recording.recorder import DEFAULT_FLUSH_PERIOD_S, Recorder
from qbotd.runtime.records import TickRecord

__all__ = ["RecordingBench", "bench_ticks", "main", "recording_bytes"]

RATE_HZ: Final = 100.0
OLD_BATCH: Final = 25  # 3be07c8: drained every 0.25 s
OLD_BYTES_PER_TICK_3BE07C8: Final = 1324.0  # qbotd sim --duration 27 at 3be07c8, measured


@dataclass(frozen=True, slots=True)
class RecordingBench:
    """ticks: ticks written each way. bytes_per_tick: the daemon's file, compacted;
    live_bytes_per_tick: the same before compaction (what a killed run leaves);
    old_bytes_per_tick: 3be07c8's way. cpu_s_per_1000_ticks / old_...: writer CPU.
    compact_cpu_s_per_1000_ticks: the compaction child's CPU. flush_period_s: now's."""

    ticks: int
    bytes_per_tick: float
    live_bytes_per_tick: float
    old_bytes_per_tick: float
    cpu_s_per_1000_ticks: float
    old_cpu_s_per_1000_ticks: float
    compact_cpu_s_per_1000_ticks: float
    flush_period_s: float


def bench_ticks(n: int, *, seed: int = 1) -> list[TickRecord]:
    """``n`` ticks of a 100 Hz run on the r = 0.5 m, T = 9 s circle, with a real run's noise:
    wake jitter in t_s, timing figures of tens of µs, gains drifting along the table."""
    rng = random.Random(seed)
    w = 2 * math.pi / 9.0
    ticks: list[TickRecord] = []
    for seq in range(n):
        late = abs(rng.gauss(0.0, 2e-4))
        t = seq / RATE_HZ + late
        nominal = (0.5 * math.cos(w * t), 0.5 * math.sin(w * t), math.pi / 2 + w * t)
        decay = math.exp(-t)
        ex, ey, eth = (a * decay + rng.gauss(0.0, 1e-3) for a in (-0.1, 0.02, 0.05))
        error = (ex, ey, eth)
        pose = (nominal[0] + error[0], nominal[1] + error[1], nominal[2] + error[2])
        drift = [0.05 * math.sin(w * t + i) for i in range(6)]
        gains = (1 + drift[0], drift[1], drift[2], drift[3], 1 + drift[4], 1.2 + drift[5])
        ticks.append(TickRecord(
            seq=seq, t_s=t, stamp_s=1000.0 + t, pose=pose, nominal=nominal, error=error,
            u=(0.5 * w + rng.gauss(0.0, 1e-2), w + rng.gauss(0.0, 1e-2)), mode="running",
            gains=gains, pose_age_s=abs(rng.gauss(4e-3, 2e-3)), lateness_s=late,
            compute_s=abs(rng.gauss(3e-4, 1e-4)),
            pose_measured=(pose[0] + rng.gauss(0.0, 1e-3), pose[1] + rng.gauss(0.0, 1e-3),
                           pose[2] + rng.gauss(0.0, 5e-3)),
        ))  # fmt: skip
    return ticks


def _reference() -> np.ndarray:
    angles = np.linspace(0.0, 2 * math.pi, 2000)
    return np.column_stack((0.5 * np.cos(angles), 0.5 * np.sin(angles)))


def _cpu(work: Callable[[], None]) -> float:
    start = time.process_time()
    work()
    return time.process_time() - start


def _now_way(path: Path, ticks: list[TickRecord]) -> tuple[float, int, float]:
    """(writer CPU s, size before compaction, compaction CPU s), as RunRecordings does."""
    recorder = Recorder(path, recording_name=path.stem)
    recorder.open()  # while idle, not counted against the run
    recorder.start(_reference(), threaded=False)
    batch = int(RATE_HZ * DEFAULT_FLUSH_PERIOD_S)

    def write() -> None:
        for i in range(0, len(ticks), batch):
            recorder.write(ticks[i : i + batch])
        recorder.close()

    cpu_s = _cpu(write)
    live = path.stat().st_size
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    compact_rrd(path)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    compact_s = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
    return cpu_s, live, compact_s


def _old_send_ticks(stream: rr.RecordingStream, ticks: list[TickRecord]) -> None:
    """3be07c8's send_ticks: an array per field, then one send_columns per entity."""
    indexes = [
        rr.TimeColumn(TIMELINE, duration=np.array([r.t_s for r in ticks])),
        rr.TimeColumn("tick", sequence=np.array([r.seq for r in ticks])),
    ]
    pose = np.array([r.pose for r in ticks], dtype=np.float64)
    error = np.array([r.error for r in ticks], dtype=np.float64)
    u = np.array([r.u for r in ticks], dtype=np.float64)
    gains = np.array([r.gains for r in ticks], dtype=np.float64)
    timing = np.array([(r.pose_age_s, r.lateness_s, r.compute_s) for r in ticks])
    stream.send_columns(
        "xy/actual", indexes=indexes, columns=rr.Points2D.columns(positions=pose[:, :2])
    )
    heading = 0.08 * np.column_stack((np.cos(pose[:, 2]), np.sin(pose[:, 2])))
    stream.send_columns(
        "xy/robot", indexes=indexes,
        columns=rr.Arrows2D.columns(origins=pose[:, :2], vectors=heading),
    )  # fmt: skip
    columns = {
        "error/ex": error[:, 0], "error/ey": error[:, 1], "error/etheta": error[:, 2],
        "u/v": u[:, 0], "u/omega": u[:, 1],
        "timing/pose_age_s": timing[:, 0], "timing/lateness_s": timing[:, 1],
        "timing/compute_s": timing[:, 2],
        **{f"gains/{name}": gains[:, i] for i, name in enumerate(GAIN_NAMES)},
    }  # fmt: skip
    for entity, values in columns.items():
        stream.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(scalars=values))


def _old_way(path: Path, ticks: list[TickRecord]) -> float:
    stream = rr.RecordingStream(
        "qbotd",
        batcher_config=rr.ChunkBatcherConfig(flush_tick=datetime.timedelta(seconds=0.125)),
    )
    stream.set_sinks(rr.FileSink(path), default_blueprint=make_blueprint())
    stream.send_recording_name(path.stem)
    log_static(stream, _reference())
    stream.flush(timeout_sec=5.0)

    def write() -> None:
        for i in range(0, len(ticks), OLD_BATCH):
            _old_send_ticks(stream, ticks[i : i + OLD_BATCH])
            stream.flush(timeout_sec=2.0)
        stream.disconnect()

    return _cpu(write)


def recording_bytes(ticks: int = 2700) -> RecordingBench:
    """Write ``ticks`` ticks the daemon's way and 3be07c8's, and measure both."""
    if ticks < 100:
        raise ValueError("ticks must be at least 100")
    records = bench_ticks(ticks)
    per_k = 1000.0 / ticks
    with tempfile.TemporaryDirectory(prefix="qbotd-recbench-") as tmp:
        now_path, old_path = Path(tmp, "now.rrd"), Path(tmp, "old.rrd")
        cpu_s, live, compact_s = _now_way(now_path, records)
        old_cpu_s = _old_way(old_path, records)
        size, old_size = now_path.stat().st_size, old_path.stat().st_size
    return RecordingBench(
        ticks=ticks,
        bytes_per_tick=size / ticks,
        live_bytes_per_tick=live / ticks,
        old_bytes_per_tick=old_size / ticks,
        cpu_s_per_1000_ticks=cpu_s * per_k,
        old_cpu_s_per_1000_ticks=old_cpu_s * per_k,
        compact_cpu_s_per_1000_ticks=compact_s * per_k,
        flush_period_s=DEFAULT_FLUSH_PERIOD_S,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m qbotd.recording.bench", description=(
        "Recording bytes per tick and writer CPU: the daemon's way beside 3be07c8's."))  # fmt: skip
    parser.add_argument("--ticks", type=int, default=2700, help="ticks to write (default 2700)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.ticks < 100:
        parser.error("--ticks must be at least 100")
    result = recording_bytes(args.ticks)
    if args.json:
        print(json.dumps(asdict(result)))
        return 0
    print(f"recording of {result.ticks} ticks at {RATE_HZ:.0f} Hz       now     3be07c8")
    print(f"  bytes per tick (file size / ticks)  {result.bytes_per_tick:7.0f} "
          f"{result.old_bytes_per_tick:7.0f}   (3be07c8's qbotd sim: "
          f"{OLD_BYTES_PER_TICK_3BE07C8:.0f})")  # fmt: skip
    print(f"  before compaction (a killed run)    {result.live_bytes_per_tick:7.0f}")
    print(f"  writer CPU s per 1000 ticks         {result.cpu_s_per_1000_ticks:7.3f} "
          f"{result.old_cpu_s_per_1000_ticks:7.3f}")  # fmt: skip
    print(f"  compaction CPU s per 1000 ticks     {result.compact_cpu_s_per_1000_ticks:7.3f}"
          "   (a child process, at the run's end)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
