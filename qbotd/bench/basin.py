"""The basin sweep's benchmark: the issue's acceptance sweep beside the one-at-a-time way.

The acceptance sweep (circle_r0.5_T9, +-1 m and every heading at 0.1 m / pi/8: 7,056
starts) is timed ``repeats`` times for each worker count, wall clock including the
workers' start-up; in the same run a few of its starts go one at a time through
``qbotd simulate``'s daemon loop (qbotd.sim.inprocess.simulate), and their mean cost times
7,056 is the simple way's figure. A benchmark, not a test: it reports (``qbotd bench``
may call :func:`bench_basin`; ``python -m qbotd.bench.basin`` prints it).
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from drivers.hal import Pose2D
from qbotd.basin.grid import make_grid, sweep_setup
from qbotd.basin.sweep import sweep
from qbotd.config import Config
from qbotd.control.table_source import open_table
from qbotd.sim.inprocess import simulate

__all__ = ["bench_basin", "main"]

TABLE = "builtin:circle_r0.5_T9"


def bench_basin(
    *,
    jobs: Sequence[int] = (1, 2),
    repeats: int = 3,
    few: int = 5,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Wall times of the acceptance sweep per worker count, and the one-at-a-time way."""
    say = progress or (lambda _: None)
    table = open_table(TABLE)
    grid = make_grid((-1.0, 1.0), (-1.0, 1.0), (-math.pi, math.pi), 0.1, math.pi / 8)
    setup = sweep_setup(Config(), table, table_name=TABLE)
    starts = grid.starts()
    sweeps: dict[str, list[float]] = {}
    for n in jobs:
        for r in range(repeats):
            result = sweep(table, grid, setup, jobs=n)
            sweeps.setdefault(str(n), []).append(round(result.elapsed_s, 2))
            say(f"sweep of {len(starts)} starts, {n} jobs, run {r + 1}: {result.elapsed_s:.1f} s")
    picks = starts[np.random.default_rng(0).choice(len(starts), few, replace=False)]
    began = time.perf_counter()
    for s in picks.tolist():
        simulate(table, Pose2D(*s), check_gate=False)
    per_start_s = (time.perf_counter() - began) / few
    say(f"one at a time: {per_start_s * 1e3:.0f} ms a start ({few} starts)")
    best = min(min(v) for v in sweeps.values())
    return {
        "table": TABLE,
        "starts": len(starts),
        "sweep_s": sweeps,
        "sweep_s_median": {k: statistics.median(v) for k, v in sweeps.items()},
        "one_at_a_time_s_per_start": round(per_start_s, 4),
        "one_at_a_time_s_extrapolated": round(per_start_s * len(starts), 1),
        "speedup_best": round(per_start_s * len(starts) / best, 1),
        "target_s": 60.0,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Print the benchmark as one JSON object (progress on stderr)."""
    args = list(sys.argv[1:] if argv is None else argv)
    repeats = int(args[0]) if args else 3
    report = bench_basin(
        repeats=repeats, progress=lambda m: print(f"basin bench: {m}", file=sys.stderr, flush=True)
    )
    print(json.dumps(report))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
