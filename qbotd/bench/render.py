"""The text form of ``qbotd bench``'s report: ours beside the simple way, and the target."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["lines", "render_rounds", "rounds_lines"]

Row = Callable[..., str]


def _f(value: Any, unit: str = "", scale: float = 1.0, digits: int = 3) -> str:
    if not isinstance(value, (int, float)):
        return "n/a"
    return f"{value * scale:.{digits}f}{unit}"


def _ratio(num: Any, den: Any) -> str:
    ok = isinstance(num, (int, float)) and isinstance(den, (int, float)) and den > 0
    return f"{num / den:.2f}" if ok else "n/a"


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
        wakes = proc.get("thread_wakes_hz", {})
        for name, cores in proc["threads"].items():
            yield row(f"  {name}", _f(cores), "", f"{_f(wakes.get(name), digits=0)} wakes/s")
    yield row(
        "the job's wakes alone, at the host's",
        f"{_f(job.get('event_wake_floor_cores'))}-{_f(job.get('wake_floor_cores'))}",
        "",
        f"{_f(job.get('job_wakes_hz'), digits=0)} wakes/s x {_host_wake_us(report)} us a wake"
        " (by an event - by a timer)",
    )
    yield "Recording:"
    yield row(
        "bytes per tick (this run)",
        _f(job.get("recording_bytes_per_tick"), digits=0),
        _f(before["recording_bytes_per_tick"], digits=0),
        f"<= {target['recording_bytes_per_tick']:.0f}",
    )
    yield "Side by side (ours / the simple way, in this run):"
    rec, nn, kb = report.get("recording", {}), report.get("natnet", {}), report.get("kobuki", {})
    lat, flood, tick = job.get("latency", {}), job.get("flood", {}), report.get("tick", {})
    yield row(
        "recording B/tick, new / old way",
        _f(rec.get("bytes_per_tick"), digits=0),
        _f(rec.get("old_bytes_per_tick"), digits=0),
        "",
    )
    yield row(
        "NatNet 10-body frames/s, fast / full",
        _f(nn.get("fast_10_body_hz"), digits=0),
        _f(nn.get("full_10_body_hz"), digits=0),
        f"x{_f(nn.get('ratio_10_body'), digits=1)} (>= {target['natnet_speedup_10_body']})",
    )
    yield row(
        "NatNet 1-body frames/s, fast / full",
        _f(nn.get("fast_1_body_hz"), digits=0),
        _f(nn.get("full_1_body_hz"), digits=0),
        f"x{_f(nn.get('ratio_1_body'), digits=1)}",
    )
    yield row(
        "Kobuki packets/s, driver / plain",
        _f(kb.get("driver_pps"), digits=0),
        _f(kb.get("plain_pps"), digits=0),
        f"plain/driver {_f(kb.get('ratio'), digits=2)}",
    )
    yield row(
        "state latency p50 us, daemon / plain",
        _f(lat.get("daemon_p50_s"), scale=1e6, digits=0),
        _f(lat.get("plain_p50_s"), scale=1e6, digits=0),
        f"x{_f(lat.get('ratio_p50'), digits=2)} (<= {target['latency_p50_ratio']})",
    )
    yield row(
        "ticks/s under 1000 commands/s",
        _f(flood.get("tick_rate_hz"), digits=1),
        "",
        f"overruns {flood.get('overruns')}",
    )
    yield row(
        "one tick p50 us, in loop / back to back",
        _f(tick.get("in_loop_p50_s"), scale=1e6, digits=0),
        _f(tick.get("back_to_back_p50_s"), scale=1e6, digits=0),
        "",
    )
    host = report.get("host", {})
    yield row(
        "Python work us, after 10 ms sleep / b2b",
        _f(host.get("work_after_sleep_s"), scale=1e6, digits=0),
        _f(host.get("work_back_to_back_s"), scale=1e6, digits=0),
        f"x{_f(host.get('cold_factor'), digits=1)} (the host's, not qbotd's)",
    )
    yield row(
        "the same, after 10 ms of spinning",
        _f(host.get("work_after_spin_s"), scale=1e6, digits=0),
        _f(host.get("work_back_to_back_s"), scale=1e6, digits=0),
        f"{_ratio(host.get('work_after_spin_s'), host.get('work_after_sleep_s'))} of the "
        "sleep's (near 1: the host's, not the waiting)",
    )
    yield row(
        "a thread that only wakes at 100 Hz",
        _f(host.get("idle_thread_cores")),
        _f(host.get("woken_thread_cores")),
        "cores: by its timer / by datagrams (host)",
    )
    yield "Details:"
    for section in ("recording", "natnet", "kobuki", "tick", "host"):
        yield f"{section}:"
        yield from _generic(report.get(section), row)
    for section in ("latency", "flood"):
        yield f"{section}:"
        yield from _generic(job.get(section), row)
    summary = job.get("summary", {})
    yield "The job's loop:"
    for key in ("mode", "loop_rate_hz", "lateness_p99_s", "compute_p99_s", "overruns"):
        yield row(key, str(summary.get(key)), "")
    if job.get("log_tail"):
        yield "The job's log, last lines (its run did not finish):"
        yield from (f"  {line}" for line in job["log_tail"])


def _host_wake_us(report: dict[str, Any]) -> str:
    host = report.get("host", {})
    event_s, timer_s = host.get("event_wake_cost_s"), host.get("wake_cost_s")
    return f"{_f(event_s, scale=1e6, digits=0)}-{_f(timer_s, scale=1e6, digits=0)}"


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


def _spread(s: dict[str, Any] | None, digits: int) -> str:
    if not s or s.get("median") is None:
        return "n/a"
    return (f"{_f(s['median'], digits=digits)} ({_f(s['min'], digits=digits)}-"
            f"{_f(s['max'], digits=digits)})")  # fmt: skip


def rounds_lines(result: dict[str, Any], row: Row) -> Iterator[str]:
    """``qbotd bench --rounds``: each configuration's median (range), and B over A paired."""
    from qbotd.bench.rounds import FIGURES

    labels = result["configs"]
    n = result["rounds"]
    yield f"qbotd bench, {n} round{'' if n == 1 else 's'}: " + " | ".join(
        f"{chr(65 + i)} = {label}" for i, label in enumerate(labels)
    )
    paired = result.get("paired_ratio")
    yield row("figure: median (range)", *(chr(65 + i) for i in range(len(labels))),
              *(["B / A, paired"] if paired else []))  # fmt: skip
    for key, title in FIGURES:
        digits = 0 if key.endswith("_hz") or key == "overruns" else 3
        cells = [_spread(result["spread"][label].get(key), digits) for label in labels]
        if paired:
            cells.append(_spread(paired.get(key), 3))
        yield row(title, *cells)
    for run in result["runs"]:
        if run.get("mode") != "finished":
            yield f"  round {run['round']} ({run['config']}): the run ended {run.get('mode')}"


def _rounds_row(name: str, *cells: str) -> str:
    return f"  {name:<40}" + "".join(f" {cell:>22}" for cell in cells)


def render_rounds(result: dict[str, Any]) -> str:
    """``--rounds``: the spread of each figure per configuration, and B over A paired."""
    return "\n".join(rounds_lines(result, _rounds_row))
