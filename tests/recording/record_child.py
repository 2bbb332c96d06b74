"""Child process for the crash test: records ticks at 100 Hz in real time until killed.

Prints ``seq <n>`` after each record_tick, so the parent knows what was handed over when.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from qbotd.recording import Recorder
from qbotd.telemetry.demo import make_tick


def main() -> None:
    path = Path(sys.argv[1])
    angles = np.linspace(0.0, 2 * math.pi, 400)
    recorder = Recorder(path)
    recorder.start(np.column_stack((0.5 * np.cos(angles), 0.5 * np.sin(angles))))
    print("ready", flush=True)
    t0 = time.monotonic()
    for seq in range(100_000):
        recorder.record_tick(make_tick(seq))
        print(f"seq {seq} {time.monotonic():.6f}", flush=True)
        time.sleep(max(0.0, t0 + (seq + 1) * 0.01 - time.monotonic()))


if __name__ == "__main__":
    main()
