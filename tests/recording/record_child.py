"""Child process for the crash tests: records ticks at 100 Hz in real time until killed.

``python -m tests.recording.record_child FILE FLUSH_PERIOD_S`` (from the repository's top):
one run through RunRecordings (the daemon's way), with a fixed file. Prints ``ready`` once
the run started, then ``seq <n> <monotonic s>`` after each record_tick, so the parent knows
what was handed over when.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from qbotd.config.outputs import RecordingSection
from qbotd.recording.run import RunRecordings
from qbotd.runtime.records import Event
from tests.telemetry.ticks import make_tick


def main() -> None:
    path, period_s = Path(sys.argv[1]), float(sys.argv[2])
    angles = np.linspace(0.0, 2 * math.pi, 400)
    circle = np.column_stack((0.5 * np.cos(angles), 0.5 * np.sin(angles)))
    recordings = RunRecordings(
        directory=path.parent, path=path, nominal_path=lambda: circle,
        settings=RecordingSection(flush_period_s=period_s),
    )  # fmt: skip
    recordings.record_event(Event("starting", time.monotonic(), "run"))
    deadline = time.monotonic() + 10.0
    while recordings.state.state != "recording" and time.monotonic() < deadline:
        time.sleep(0.01)
    print("ready", flush=True)
    t0 = time.monotonic()
    for seq in range(100_000):
        recordings.record_tick(make_tick(seq))
        print(f"seq {seq} {time.monotonic():.6f}", flush=True)
        time.sleep(max(0.0, t0 + (seq + 1) * 0.01 - time.monotonic()))


if __name__ == "__main__":
    main()
