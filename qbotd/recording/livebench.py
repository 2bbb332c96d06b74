"""Live-view benchmark: what serving the runs to viewers costs the recorder, beside no server.

``live_view_cost(ticks)`` writes the same ticks of a 100 Hz run (one ``Recorder.write`` a
flush period, as RunRecordings does) three times in one process: to the file alone; to the
file and the live server with nobody watching; and with a viewer (the rerun CLI saving what
it receives, a child process) connected. Per way: this process's CPU per 1000 ticks (the
writer's calls and Rerun's threads, the server's included) and the slowest write of a batch.
The viewer's own CPU is not counted (another process; on the robot it is another machine).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from qbotd.recording.bench import RATE_HZ, _reference, bench_ticks
from qbotd.recording.live import LiveServer
from qbotd.recording.recorder import DEFAULT_FLUSH_PERIOD_S, Recorder

__all__ = ["LiveViewBench", "live_view_cost"]


@dataclass(frozen=True, slots=True)
class LiveViewBench:
    """CPU s per 1000 ticks and the slowest batch write (s), per way."""

    ticks: int
    file_cpu_per_1000_s: float
    served_cpu_per_1000_s: float
    watched_cpu_per_1000_s: float
    file_worst_write_s: float
    served_worst_write_s: float
    watched_worst_write_s: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _write(path: Path, ticks: list[Any], live_url: str | None) -> tuple[float, float]:
    recorder = Recorder(path, live_url=live_url)
    recorder.open()
    recorder.start(_reference(), threaded=False)
    batch, worst_s = int(RATE_HZ * DEFAULT_FLUSH_PERIOD_S), 0.0
    cpu0 = time.process_time()
    for i in range(0, len(ticks), batch):
        t0 = time.perf_counter()
        recorder.write(ticks[i : i + batch])
        worst_s = max(worst_s, time.perf_counter() - t0)
    recorder.close()
    return 1000.0 * (time.process_time() - cpu0) / len(ticks), worst_s


def live_view_cost(ticks: int = 2700) -> LiveViewBench:
    """The three ways on ``ticks`` ticks (2700: the thesis's 27 s run)."""
    data = bench_ticks(ticks)
    with tempfile.TemporaryDirectory(prefix="qbotd-livebench-") as tmp:
        d = Path(tmp)
        file_cpu, file_worst = _write(d / "file.rrd", data, None)
        with LiveServer(port=0) as live:
            served_cpu, served_worst = _write(d / "served.rrd", data, live.url)
        with LiveServer(port=0) as live:
            viewer = subprocess.Popen(
                [sys.executable, "-m", "rerun", "--bind", "127.0.0.1", "--connect", live.url,
                 "--save", str(d / "viewer.rrd")],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )  # fmt: skip
            try:
                time.sleep(1.0)  # let it connect (it starts in about 0.3 s)
                watched_cpu, watched_worst = _write(d / "watched.rrd", data, live.url)
            finally:
                viewer.kill()
                viewer.wait(timeout=10.0)
    return LiveViewBench(ticks, file_cpu, served_cpu, watched_cpu,
                         file_worst, served_worst, watched_worst)  # fmt: skip


if __name__ == "__main__":
    import json

    print(json.dumps(live_view_cost(int(sys.argv[1]) if len(sys.argv) > 1 else 2700).to_dict()))
