"""``qbotd bench --rounds N [--against CONFIG]``: the main job measured again and again, two
configurations alternating, with the spread of every figure and their paired ratio.

Why: on a shared machine the job's CPU moves with the host by a third or more from one
minute to the next, so one run of each of two codes or configurations says nothing. Runs
one at a time, alternating A, B, A, B, and each compared with its neighbour, do: the host
changes little between neighbours. The daemon's CPU is also given over the world
simulator's (whose code is the same in both) as a yardstick for the host's speed in that
very run. Two jobs at once, side by side, would hide the wakes' cost (the CPUs then rarely
go idle), so the rounds never overlap.
"""

from __future__ import annotations

import logging
import statistics
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Final

from qbotd.bench.job import SimJob, free_port, job_duration_s

__all__ = ["FIGURES", "figures_of", "measure_rounds", "spread", "summarise"]

logger = logging.getLogger(__name__)

# (key, what it is): the figures each round gives, from one job's report
FIGURES: Final = (
    ("job_cores", "whole job, cores"),
    ("daemon_cores", "daemon, cores"),
    ("world_cores", "world simulator, cores"),
    ("daemon_over_world", "daemon over world (the host's yardstick)"),
    ("job_wakes_hz", "the job's wakes a second"),
    ("loop_wakes_hz", "the loop thread's wakes a second"),
    ("latency_p50_ratio", "state latency p50, x plain publisher"),
    ("flood_tick_rate_hz", "ticks a second under the flood"),
    ("overruns", "overruns in the run"),
)


def figures_of(job: dict[str, Any]) -> dict[str, float | None]:
    """One round's figures from a job's report (None where a part failed)."""
    cores = {p["process"]: p["cores"] for p in job.get("cpu", [])}
    loop = {p["process"]: p.get("thread_wakes_hz", {}) for p in job.get("cpu", [])}
    daemon, world = cores.get("daemon"), cores.get("world")
    latency, flood = job.get("latency", {}), job.get("flood", {})
    summary = job.get("summary", {})
    return {
        "job_cores": job.get("job_cores"),
        "daemon_cores": daemon,
        "world_cores": world,
        "daemon_over_world": daemon / world if daemon is not None and world else None,
        "job_wakes_hz": job.get("job_wakes_hz"),
        "loop_wakes_hz": loop.get("daemon", {}).get("main"),  # the daemon's main thread
        "latency_p50_ratio": latency.get("ratio_p50"),
        "flood_tick_rate_hz": flood.get("tick_rate_hz"),
        "overruns": summary.get("overruns"),
    }


def spread(values: Sequence[float | None]) -> dict[str, float | int | None]:
    """Median, least and most of the values there are (NaN and None left out), and how many."""
    got = [float(v) for v in values if isinstance(v, (int, float)) and v == v]
    if not got:
        return {"median": None, "min": None, "max": None, "n": 0}
    return {"median": statistics.median(got), "min": min(got), "max": max(got), "n": len(got)}


def measure_rounds(
    configs: Sequence[Path | None],
    rounds: int,
    *,
    cpu_s: float,
    latency_s: float,
    flood_s: float,
    progress: Callable[[str], None],
) -> dict[str, Any]:
    """``rounds`` rounds, each one job per configuration in turn (None: the defaults)."""
    labels = [str(c) if c is not None else "defaults" for c in configs]
    duration_s = job_duration_s(cpu_s, latency_s, flood_s)
    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="qbotd-bench-") as tmp:
        for r in range(rounds):
            for i, config in enumerate(configs):
                progress(f"round {r + 1} of {rounds}: {labels[i]}")
                job = SimJob(Path(tmp) / f"r{r}-{i}.rrd", free_port(), duration_s=duration_s,
                             config=config)  # fmt: skip
                try:
                    measured = job.measure(cpu_s=cpu_s, latency_s=latency_s, flood_s=flood_s,
                                           progress=progress)  # fmt: skip
                except Exception as exc:  # a benchmark reports a broken round and goes on
                    logger.exception("round %d (%s) failed", r + 1, labels[i])
                    measured = {"summary": {"mode": f"error: {type(exc).__name__}: {exc}"}}
                runs.append({"round": r + 1, "config": labels[i], **figures_of(measured),
                             "mode": measured.get("summary", {}).get("mode")})  # fmt: skip
    return summarise(runs, labels, rounds)


def summarise(runs: list[dict[str, Any]], labels: Sequence[str], rounds: int) -> dict[str, Any]:
    """The runs (in the order run: each round, each configuration) with each figure's spread
    per configuration and, for two, each B over the A just before it."""
    per_config = {
        label: {key: spread([run[key] for run in runs if run["config"] == label])
                for key, _ in FIGURES}
        for label in labels
    }  # fmt: skip
    result: dict[str, Any] = {"configs": list(labels), "rounds": rounds, "runs": runs,
                              "spread": per_config}  # fmt: skip
    if len(labels) == 2:
        pairs = list(zip(runs[0::2], runs[1::2], strict=True))
        result["paired_ratio"] = {
            key: spread([b[key] / a[key] if a[key] and b[key] is not None else None
                         for a, b in pairs])
            for key, _ in FIGURES
        }  # fmt: skip
    return result
