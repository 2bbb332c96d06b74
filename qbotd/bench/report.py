"""``qbotd bench``: what one robot's daemon costs, measured in one run beside the simple way.

One command, in this order (about a minute; progress on stderr):

1. the main job, ``qbotd sim`` (daemon + world simulator, telemetry and recording on), as
   its own processes on a free loopback port: steady-state CPU of each process and of each
   named thread, then state telemetry latency beside a plain zenoh publisher of the same
   payload in the same run, then (optional) a command flood and the loop's rate under it;
   at its end the recording's bytes per tick and the loop's own statistics;
2. in this process: the recording way against the old per-tick way, NatNet rigid-body
   extraction against the full decoder (1-body and 10-body frames), Kobuki feedback
   decoding against a plain struct decoder, and one control tick's cost back to back
   against the same tick inside a 100 Hz loop (where the cache is cold after each sleep),
   and the host's yardstick (``qbotd.bench.host``), against which the job's wakes a second
   (per thread, from ``/proc``) are priced.

``--rounds N`` / ``--against CONFIG`` run only the job, again and again, one run at a time,
two configurations alternating (``qbotd.bench.rounds``).

Figures of the code before issue 10 (3be07c8) that cannot be rerun here are printed as
"before" constants beside today's, with the target. A benchmark, not a test: it reports.
"""

from __future__ import annotations

import argparse
import functools
import json
import logging
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path
from typing import Any, Final

from qbotd.bench.job import BenchJobError, SimJob, free_port, job_duration_s

__all__ = ["add_parser", "main", "tick_cost"]

logger = logging.getLogger(__name__)

# Measured at 3be07c8 on the 2-core machine, idle, 12 s windows (the issue's own figures
# in brackets): the whole job 0.22 core (0.62), the daemon 0.152, the world 0.063; a
# recording 1300 B/tick (3800); a tick 30 us back to back, 310-450 us in the loop.
BEFORE: Final = {
    "job_cores": 0.215,
    "daemon_cores": 0.152,
    "world_cores": 0.063,
    "recording_bytes_per_tick": 1300.0,
}
TARGET: Final = {
    "job_cores": 0.15,
    "daemon_cores": 0.08,
    "recording_bytes_per_tick": 600.0,
    "natnet_speedup_10_body": 5.0,
    "latency_p50_ratio": 1.5,
}


def _progress(message: str) -> None:
    print(f"bench: {message}", file=sys.stderr, flush=True)


@dataclass(frozen=True, slots=True)
class TickCost:
    """One daemon tick (in-process plant): back to back, and spaced by the loop's period."""

    back_to_back_p50_s: float
    in_loop_p50_s: float
    in_loop_p99_s: float

    @property
    def ratio(self) -> float:
        return self.in_loop_p50_s / max(self.back_to_back_p50_s, 1e-12)


def tick_cost(ticks: int = 300, rate_hz: float = 100.0) -> TickCost:
    """Time ``Daemon.tick`` (the daemon's real work on the in-process plant) both ways."""
    from qbotd.bench.work import Drain, daemon_work

    def run(gap_s: float) -> list[float]:
        with Drain() as drain:
            work = daemon_work(drain)
            for _ in range(50):
                work(0.0)
            spent: list[float] = []
            for _ in range(ticks):
                if gap_s:
                    time.sleep(gap_s)
                t0 = time.perf_counter()
                work(0.0)
                spent.append(time.perf_counter() - t0)
        return sorted(spent)

    hot = run(0.0)
    cold = run(1.0 / rate_hz)
    return TickCost(
        back_to_back_p50_s=statistics.median(hot),
        in_loop_p50_s=statistics.median(cold),
        in_loop_p99_s=cold[int(0.99 * (len(cold) - 1))],
    )


def _plain(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        return {k: _plain(v) for k, v in asdict(value).items()}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _section(name: str, fn: Callable[[], Any]) -> Any:
    _progress(name)
    started = time.monotonic()
    try:
        result = _plain(fn())
    except Exception as exc:  # a benchmark reports a broken part and goes on
        logger.exception("%s failed", name)
        return {"error": f"{type(exc).__name__}: {exc}"}
    logger.info("%s took %.1f s", name, time.monotonic() - started)
    return result


def run_all(
    *, cpu_s: float, latency_s: float, flood_s: float, quick: bool, config: Path | None = None
) -> dict[str, Any]:
    """Every figure, as one JSON-able dict (``config``: the job's ``--config``)."""
    from drivers.bench import DECODE_BENCHMARKS
    from qbotd.recording.bench import recording_bytes

    report: dict[str, Any] = {"machine": {"cpus": os.cpu_count(), "load": os.getloadavg()}}
    with tempfile.TemporaryDirectory(prefix="qbotd-bench-") as tmp:
        job = SimJob(
            Path(tmp) / "bench.rrd",
            free_port(),
            duration_s=job_duration_s(cpu_s, latency_s, flood_s),
            config=config,
        )
        report["job"] = _section(
            "the main job (qbotd sim)",
            lambda: job.measure(
                cpu_s=cpu_s, latency_s=latency_s, flood_s=flood_s, progress=_progress
            ),
        )
    unit_s = 0.3 if quick else 1.0
    report["recording"] = _section("recording, new and old way", lambda: recording_bytes())
    for name, (title, rates) in DECODE_BENCHMARKS.items():
        report[name] = _section(title, functools.partial(rates, unit_s))
    report["tick"] = _section(
        "one tick, back to back and in the loop",
        lambda: (lambda c: {**asdict(c), "ratio": c.ratio})(tick_cost(100 if quick else 300)),
    )
    report["host"] = _section("the host: Python after a sleep", lambda: _host(quick))
    _wake_floor(report)
    report["before"], report["target"] = dict(BEFORE), dict(TARGET)
    return report


def _host(quick: bool) -> dict[str, float]:
    from qbotd.bench.host import host_figures

    figures = host_figures(100 if quick else 300)
    return {**asdict(figures), "cold_factor": figures.cold_factor,
            "wake_cost_s": figures.wake_cost_s,
            "event_wake_cost_s": figures.event_wake_cost_s}  # fmt: skip


def _wake_floor(report: dict[str, Any]) -> None:
    """The job's wakes a second at the host's prices of a bare wake (cores): what waking
    alone costs the job here, whatever each wake runs; between every wake priced as one by
    an event (the cheaper) and every wake priced as one by a timer."""
    job, host = report.get("job", {}), report.get("host", {})
    wakes_hz = job.get("job_wakes_hz")
    for key, price in (("wake_floor_cores", "wake_cost_s"),
                       ("event_wake_floor_cores", "event_wake_cost_s")):  # fmt: skip
        cost_s = host.get(price)
        if isinstance(wakes_hz, float) and isinstance(cost_s, float):
            job[key] = wakes_hz * cost_s


def _row(name: str, ours: str, other: str, note: str = "") -> str:
    return f"  {name:<38} {ours:>14}   {other:>18}   {note}"


def render(report: dict[str, Any]) -> str:
    """The report as a table: ours, beside the simple way or the figure before."""
    from qbotd.bench.render import lines

    return "\n".join(lines(report, _row))


def add_parser(sub: Any) -> None:
    """Register ``qbotd bench`` on the CLI's subparsers."""
    parser = sub.add_parser(
        "bench",
        help="what the daemon costs, beside the simple way (a benchmark, about 40 s)",
        description="Run the main job (qbotd sim, telemetry and recording on) as its own "
        "processes on a free loopback port and measure, in this order: steady-state CPU of "
        "the daemon and the world simulator per thread, state latency beside a plain zenoh "
        "publisher, the loop under a flood of 1000 commands a second, the recording's bytes "
        "per tick; then, in this process, the recording's old and new way, NatNet and Kobuki "
        "decoding, one tick back to back and inside the loop, and what the host charges for "
        "Python that sleeps (the same work back to back, after a 10 ms sleep and after 10 ms of "
        "spinning; a thread that only wakes at 100 Hz, by its timer or by datagrams), with "
        "each thread's wakes a second and what they alone cost at the host's prices. Prints "
        "a table beside the figures before issue 10 and the targets, or one JSON object. "
        "With --rounds N (N > 1) or --against only the job runs, N times, one at a time "
        "(with --against, two configs alternating): each figure's median and range, and "
        "each B over the A just before it. Progress on stderr.",
    )
    parser.add_argument(
        "--cpu-seconds", type=float, default=10.0, help="CPU window, s (default 10)"
    )
    parser.add_argument(
        "--latency-seconds", type=float, default=6.0, help="latency window, s (default 6; 0: skip)"
    )
    parser.add_argument(
        "--flood-seconds",
        type=float,
        default=4.0,
        help="command flood window, s (default 4; 0: skip)",
    )
    parser.add_argument(
        "--config", type=Path, help="the job's qbotd sim --config (keep the robot's id and keys)"
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=1,
        help="run the job this many times (one at a time) and print each figure's median and "
        "range; the in-process parts are skipped (default 1: one job and every part)",
    )
    parser.add_argument(
        "--against",
        type=Path,
        metavar="CONFIG",
        help="alternate the job, --rounds times each, between the first config (--config, "
        "else the defaults) and this one, and give each figure of this one over its "
        "neighbour's (the in-process parts are skipped)",
    )
    parser.add_argument("--quick", action="store_true", help="shorter in-process parts")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    try:
        job_duration_s(args.cpu_seconds, args.latency_seconds, args.flood_seconds)
    except BenchJobError as exc:
        print(f"qbotd bench: {exc}", file=sys.stderr)
        return 2
    for path in (args.config, args.against):
        if path is not None and not path.is_file():
            print(f"qbotd bench: no such config file: {path}", file=sys.stderr)
            return 2
    if args.rounds < 1:
        print("qbotd bench: --rounds must be >= 1", file=sys.stderr)
        return 2
    if args.rounds > 1 or args.against is not None:
        from qbotd.bench.render import render_rounds
        from qbotd.bench.rounds import measure_rounds

        configs = [args.config, *([args.against] if args.against is not None else [])]
        result = measure_rounds(configs, args.rounds, cpu_s=args.cpu_seconds,
                                latency_s=args.latency_seconds, flood_s=args.flood_seconds,
                                progress=_progress)  # fmt: skip
        print(json.dumps(result) if args.json else render_rounds(result))
        return 0
    report = run_all(
        cpu_s=args.cpu_seconds,
        latency_s=args.latency_seconds,
        flood_s=args.flood_seconds,
        quick=args.quick,
        config=args.config,
    )
    print(json.dumps(report) if args.json else render(report))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="qbotd")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["bench", *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
