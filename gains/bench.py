"""``python -m gains bench``: the speed of the gain toolchain against its goals (issue item 8).

Two figures, each the median of several runs on this machine:

- building the thesis's default table (circle r = 0.5 m, T = 9 s, 27 s, dt = 0.01 s),
  goal under 1 s;
- one ``GainTable.gain_at`` call at a random time, goal under 20 us; measured both as the
  loop calls it (into a preallocated ``out``) and allocating a new array, and judged on
  the slower of the two.

A benchmark, not a test: timings on a shared machine vary, so the command reports and
(only with ``--strict``) fails.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any, Final

import numpy as np

from gains.argtypes import int_at_least
from gains.build import build_table
from gains.table import GainTable
from gains.trajectories import Circle

__all__ = ["BUILD_GOAL_S", "GAIN_AT_GOAL_US", "BenchResult", "register", "run_benchmark"]

BUILD_GOAL_S: Final = 1.0
GAIN_AT_GOAL_US: Final = 20.0
_RADIUS_M: Final = 0.5
_PERIOD_S: Final = 9.0
_DURATION_S: Final = 27.0
_DT_S: Final = 0.01


@dataclass(frozen=True, slots=True)
class BenchResult:
    """Measured figures: build seconds per run and gain_at microseconds per call."""

    build_runs_s: tuple[float, ...]
    build_median_s: float
    gain_at_out_us: float
    gain_at_alloc_us: float
    calls: int

    @property
    def gain_at_us(self) -> float:
        """The figure judged against the goal: the slower way of calling."""
        return max(self.gain_at_out_us, self.gain_at_alloc_us)

    @property
    def build_ok(self) -> bool:
        """Build median under BUILD_GOAL_S."""
        return self.build_median_s < BUILD_GOAL_S

    @property
    def gain_at_ok(self) -> bool:
        """gain_at under GAIN_AT_GOAL_US per call."""
        return self.gain_at_us < GAIN_AT_GOAL_US


def _build() -> GainTable:
    return build_table(Circle(_RADIUS_M, _PERIOD_S), duration_s=_DURATION_S, dt_s=_DT_S)


def time_gain_at(
    table: GainTable, *, calls: int, repeats: int, seed: int = 0
) -> tuple[float, float]:
    """Median microseconds per gain_at call (into ``out``, allocating) at random times."""
    times = np.random.default_rng(seed).uniform(0.0, table.duration, calls).tolist()
    out = np.empty((2, 3))
    with_out, alloc = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        for t in times:
            table.gain_at(t, out)
        with_out.append((time.perf_counter() - start) / calls)
        start = time.perf_counter()
        for t in times:
            table.gain_at(t)
        alloc.append((time.perf_counter() - start) / calls)
    return 1e6 * statistics.median(with_out), 1e6 * statistics.median(alloc)


def run_benchmark(*, runs: int = 5, calls: int = 100_000) -> BenchResult:
    """Time ``runs`` table builds (after one warm-up) and ``calls`` gain_at calls (3 repeats)."""
    if runs < 1 or calls < 1:
        raise ValueError(f"runs and calls must be >= 1, got {runs}, {calls}")
    table = _build()  # warm-up: imports, caches
    build_runs = []
    for _ in range(runs):
        start = time.perf_counter()
        table = _build()
        build_runs.append(time.perf_counter() - start)
    out_us, alloc_us = time_gain_at(table, calls=calls, repeats=3)
    return BenchResult(
        build_runs_s=tuple(build_runs),
        build_median_s=statistics.median(build_runs),
        gain_at_out_us=out_us,
        gain_at_alloc_us=alloc_us,
        calls=calls,
    )


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the benchmark and print both figures against their goals."""
    result = run_benchmark(runs=args.runs, calls=args.calls)
    if args.json:
        print(
            json.dumps(
                {
                    **asdict(result),
                    "gain_at_us": result.gain_at_us,
                    "build_goal_s": BUILD_GOAL_S,
                    "gain_at_goal_us": GAIN_AT_GOAL_US,
                    "build_ok": result.build_ok,
                    "gain_at_ok": result.gain_at_ok,
                }
            )
        )
    else:
        runs = ", ".join(f"{s:.3f}" for s in result.build_runs_s)
        print(
            f"build circle r = {_RADIUS_M} m, T = {_PERIOD_S} s, {_DURATION_S} s, dt = {_DT_S} s: "
            f"median {result.build_median_s:.3f} s of {len(result.build_runs_s)} runs ({runs}); "
            f"goal < {BUILD_GOAL_S:g} s: {'OK' if result.build_ok else 'OVER GOAL'}"
        )
        print(
            f"gain_at: {result.gain_at_us:.2f} us per call (into out: {result.gain_at_out_us:.2f}, "
            f"allocating: {result.gain_at_alloc_us:.2f}; median of 3 x {result.calls} calls); "
            f"goal < {GAIN_AT_GOAL_US:g} us: {'OK' if result.gain_at_ok else 'OVER GOAL'}"
        )
    within = result.build_ok and result.gain_at_ok
    return 1 if args.strict and not within else 0


def register(subparsers: Any) -> None:
    """Add the ``bench`` subcommand to the ``gains`` parser."""
    bench = subparsers.add_parser(
        "bench",
        help="time the default table build and gain_at against their goals",
        description="Build the r = 0.5 m, T = 9 s, 27 s, dt = 0.01 s table several times and "
        "call gain_at at random times; print the median build time (goal < 1 s) and the time "
        "per gain_at call (goal < 20 us). Exit 0, or with --strict 1 if a goal is missed.",
    )
    bench.add_argument("--runs", type=int_at_least(1), default=5, help="builds to time (default 5)")
    bench.add_argument(
        "--calls", type=int_at_least(1), default=100_000, help="gain_at calls per repeat (100000)"
    )
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--strict", action="store_true", help="exit 1 if a goal is missed")
    bench.set_defaults(func=cmd_bench, parser=bench)


def main(argv: list[str] | None = None) -> int:
    """Standalone entry point (``python -m gains.bench``)."""
    parser = argparse.ArgumentParser(prog="python -m gains.bench")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["bench", *(sys.argv[1:] if argv is None else argv)])
    status: int = args.func(args)
    return status


if __name__ == "__main__":
    sys.exit(main())
