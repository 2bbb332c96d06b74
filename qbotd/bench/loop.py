"""Loop benchmark: ``python -m qbotd.bench`` measures qbotd's loop beside a naive sleep loop.

For each rate it runs, one after the other in the same process and with the same work in
every tick: the naive loop (work, then ``time.sleep(period)``), qbotd's ``FixedRateLoop``
on absolute deadlines, and the same with a busy-wait tail. It reports wake lateness
p50/p99/max, tick compute p99, garbage-collector pauses, and drift: the ticks an ideal
clock would have run in the same wall time against those achieved, and how late the last
tick started against its ideal time. The variants are in ``qbotd.bench.loops``; this
module is the command line, the table and the JSON report.

The work in the tick is pluggable (``work: Callable[[float], None]`` of trajectory time);
``daemon_work`` is the daemon's real tick (``qbotd.runtime.daemon.Daemon.tick``) on the
in-process plant.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from qbotd.bench.loops import BenchResult, run_absolute, run_naive
from qbotd.bench.work import Drain, daemon_work
from qbotd.runtime import rt
from qbotd.runtime.loop import MAX_RATE_HZ

__all__ = ["BenchResult", "daemon_work", "main", "run_absolute", "run_naive"]


def _us(value_s: float) -> str:
    return f"{value_s * 1e6:9.0f}" if math.isfinite(value_s) else "      nan"


def format_table(results: Sequence[BenchResult]) -> str:
    head = (
        f"{'variant':>10} {'rate':>5} {'ticks':>7} {'ideal':>7} {'skip':>5} "
        f"{'late p50':>9} {'late p99':>9} {'late max':>9} {'comp p99':>9} "
        f"{'end err':>9} {'gc max':>9} {'gc n':>5}"
    )
    lines = [head, f"{'':>10} {'Hz':>5} {'':>7} {'':>7} {'':>5} " + " ".join(["       us"] * 6)]
    for r in results:
        lines.append(
            f"{r.variant:>10} {r.rate_hz:5.0f} {r.ticks:7d} {r.ideal_ticks:7d} {r.skipped:5d} "
            f"{_us(r.lateness_p50_s)} {_us(r.lateness_p99_s)} {_us(r.lateness_max_s)} "
            f"{_us(r.compute_p99_s)} {_us(r.end_error_s)} {_us(r.gc_pause_max_s)} {r.gc_pauses:5d}"
        )
    return "\n".join(lines)


def ratios(results: Sequence[BenchResult]) -> list[dict[str, float | str]]:
    """naive / ours for each rate and each of our variants (p99 lateness, |end error|)."""
    out: list[dict[str, float | str]] = []
    for naive in (r for r in results if r.variant == "naive"):
        for ours in (r for r in results if r.rate_hz == naive.rate_hz and r.variant != "naive"):
            out.append(
                {
                    "rate_hz": naive.rate_hz,
                    "ours": ours.variant,
                    "lateness_p99": _ratio(naive.lateness_p99_s, ours.lateness_p99_s),
                    "end_error": _ratio(abs(naive.end_error_s), abs(ours.end_error_s)),
                    "tick_deficit_naive": naive.ideal_ticks - naive.ticks,
                    "tick_deficit_ours": ours.ideal_ticks - ours.ticks,
                }
            )
    return out


def _finite(value: object) -> object:
    """JSON has no NaN or infinity: those become null."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0.0 else math.inf


def _machine() -> dict[str, object]:
    governor = Path("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor")
    return {
        "python": platform.python_version(),
        "kernel": platform.release(),
        "cpus": os.cpu_count(),
        "governor": governor.read_text().strip() if governor.exists() else None,
        "sched": "fifo" if os.sched_getscheduler(0) == os.SCHED_FIFO else "other",
    }


def _rates(text: str) -> list[float]:
    try:
        rates = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"rates must be numbers like 100,500: {text!r}") from None
    if not rates or any(not 0.0 < r <= MAX_RATE_HZ for r in rates):
        raise argparse.ArgumentTypeError(f"each rate must be in (0, {MAX_RATE_HZ:g}] Hz")
    return rates


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m qbotd.bench",
        description="Benchmark qbotd's fixed-rate loop against a naive sleep-after-work loop "
        "with the daemon's tick work, one variant after the other in this process. "
        "Prints a table (lateness, compute time and end error in microseconds), or one JSON "
        "object with --json. Progress goes to stderr.",
    )
    p.add_argument("--seconds", type=float, default=60.0, help="length of each run (default 60)")
    p.add_argument("--rates", type=_rates, default=[100.0, 500.0], help="Hz, e.g. 100,500")
    p.add_argument("--quick", action="store_true", help="5 s runs (overrides --seconds)")
    p.add_argument(
        "--busy-wait-us",
        type=float,
        default=500.0,
        help="busy-wait tail of the third variant, microseconds (default 500; 0 skips it)",
    )
    p.add_argument("--fifo", type=int, metavar="PRIO", help="run under SCHED_FIFO PRIO if allowed")
    p.add_argument("--cpu", type=int, action="append", help="pin to this CPU (repeatable)")
    p.add_argument("--mlock", action="store_true", help="mlockall if allowed")
    p.add_argument("--timer-slack-ns", type=int, help="set the timer slack (default: leave it)")
    p.add_argument(
        "--gc",
        choices=("freeze", "disable", "default"),
        default="freeze",
        help="freeze after set-up (the daemon's choice), freeze and disable, or leave it",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    seconds = 5.0 if args.quick else args.seconds
    if not (math.isfinite(seconds) and 0.0 < seconds <= 3600.0):
        _parser().error("--seconds must be in (0, 3600]")
    if args.busy_wait_us < 0.0:
        _parser().error("--busy-wait-us must be >= 0")
    for rate in args.rates:
        if args.busy_wait_us * 1e-6 >= 1.0 / rate:
            _parser().error(f"--busy-wait-us must be below the period at {rate:g} Hz")
    report = rt.apply_realtime(
        fifo_priority=args.fifo, cpus=args.cpu, lock_all_memory=args.mlock,
        timer_slack_ns=args.timer_slack_ns,
    )  # fmt: skip
    results: list[BenchResult] = []
    with Drain() as drain:
        work = daemon_work(drain)
        work(0.0)  # warm up imports and caches before the freeze
        if args.gc != "default":
            rt.prepare_gc(disable=args.gc == "disable")
        for rate in args.rates:
            print(f"{rate:g} Hz, {seconds:g} s per variant", file=sys.stderr, flush=True)
            results.append(run_naive(rate, seconds, work))
            results.append(run_absolute(rate, seconds, work, busy_wait_s=0.0))
            if args.busy_wait_us > 0.0:
                busy_s = args.busy_wait_us * 1e-6
                results.append(run_absolute(rate, seconds, work, busy_wait_s=busy_s))
        dropped = drain.dropped
    gc.enable()
    settings = {
        "seconds": seconds,
        "rates_hz": args.rates,
        "busy_wait_us": args.busy_wait_us,
        "gc": args.gc,
        "rt": asdict(report),
        "queue_dropped": dropped,
    }
    if args.json:
        doc = {
            "machine": _machine(),
            "settings": settings,
            "results": [asdict(r) for r in results],
            "ratios_naive_over_ours": ratios(results),
        }
        print(json.dumps(_finite(doc), allow_nan=False))
    else:
        print(f"machine: {_machine()}")
        print(f"settings: {settings}")
        print(format_table(results))
        for row in ratios(results):
            print(
                f"{row['rate_hz']:g} Hz naive/{row['ours']}: lateness p99 "
                f"x{row['lateness_p99']:.3g}, |end error| x{row['end_error']:.3g}, tick deficit "
                f"{row['tick_deficit_naive']}"
                f" vs {row['tick_deficit_ours']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
