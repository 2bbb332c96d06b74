"""The text form of ``qbotd bench``'s report: ours beside the simple way, and the target."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["lines"]

Row = Callable[..., str]


def _f(value: Any, unit: str = "", scale: float = 1.0, digits: int = 3) -> str:
    if not isinstance(value, (int, float)):
        return "n/a"
    return f"{value * scale:.{digits}f}{unit}"


def lines(report: dict[str, Any], row: Row) -> Iterator[str]:
    """The report, one line per figure."""
    before, target = report["before"], report["target"]
    job = report.get("job", {})
    yield "qbotd bench (figures of this run; 'before' = the code before issue 10)"
    yield row("figure", "now", "before / simple", "target")
    yield "CPU, steady state (cores):"
    yield row(
        "whole job", _f(job.get("job_cores")), _f(before["job_cores"]), f"<= {target['job_cores']}"
    )
    for proc in job.get("cpu", []):
        label = proc["process"]
        yield row(
            label,
            _f(proc["cores"]),
            _f(before.get(f"{label}_cores")),
            f"<= {target['daemon_cores']}" if label == "daemon" else "",
        )
        for name, cores in proc["threads"].items():
            yield row(f"  {name}", _f(cores), "")
    yield "Recording:"
    yield row(
        "bytes per tick (this run)",
        _f(job.get("recording_bytes_per_tick"), digits=0),
        _f(before["recording_bytes_per_tick"], digits=0),
        f"<= {target['recording_bytes_per_tick']:.0f}",
    )
    for section in ("recording", "natnet", "kobuki", "tick"):
        yield f"{section}:"
        yield from _generic(report.get(section), row)
    for section in ("latency", "flood"):
        yield f"{section}:"
        yield from _generic(job.get(section), row)
    summary = job.get("summary", {})
    yield "The job's loop:"
    for key in ("mode", "loop_rate_hz", "lateness_p99_s", "compute_p99_s", "overruns"):
        yield row(key, str(summary.get(key)), "")


def _generic(value: Any, row: Row, prefix: str = "") -> Iterator[str]:
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict):
                yield from _generic(item, row, f"{prefix}{key}.")
            else:
                yield row(
                    f"{prefix}{key}",
                    _f(item, digits=6) if isinstance(item, float) else str(item),
                    "",
                )
    elif value is not None:
        yield row(prefix or "value", str(value), "")
