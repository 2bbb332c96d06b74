"""``qbotd sim`` watched over zenoh: state at the loop rate, lateness and overruns unchanged.

Wake lateness p99 on a shared two-core machine swings by an order of magnitude with the
background load, so each comparison runs the telemetry-on and telemetry-off daemons at the
same time (same background), repeats the pair, and compares the better run of each kind.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from tests.system.conftest import Spawn, StateLog, finite3, free_port, sim_args

# Rates, live delivery and lateness ratios are wall-clock properties.
pytestmark = [pytest.mark.system, pytest.mark.timing, pytest.mark.alone]

DURATION_S = 8.0
PAIRS = 2  # the best of two pairs: CI's time is near its 15-minute limit
RATE_TOLERANCE = 0.02
# Generous: on the shared VM the p99 lateness of one 8 s run alone spreads 0.5 to 2.0 ms
# (three runs without telemetry, one CI run); telemetry that held up the loop would show
# as several ms, a fraction of the 10 ms period.
LATENESS_RATIO = 2.0
LATENESS_FLOOR_S = 1.0e-3
HOST_STALL_OVERRUNS = 2


def check_fields(state: dict[str, Any]) -> None:
    """The state fields of qbotd/telemetry/SCHEMA.md with their types; pose and error are NaN only without a pose."""
    assert isinstance(state["seq"], int) and state["seq"] >= 0
    assert isinstance(state["t"], float) and isinstance(state["stamp"], float)
    for key in ("pose", "nominal", "error"):
        value = state[key]
        assert isinstance(value, list) and len(value) == 3, (key, value)
        assert all(isinstance(v, float) for v in value), (key, value)
    assert finite3(state["nominal"])
    if state["pose_age"] is None:
        assert all(math.isnan(v) for v in state["pose"]), state
    else:
        assert finite3(state["pose"]) and finite3(state["error"]), state
        for i in (0, 1):
            assert math.isclose(
                state["error"][i], state["pose"][i] - state["nominal"][i], abs_tol=1e-9
            ), state
    assert len(state["u"]) == 2 and all(isinstance(v, float) for v in state["u"])
    assert isinstance(state["mode"], str)


def check_rate(log: StateLog, summary: dict[str, Any]) -> float:
    """The subscriber got the running period's ticks at the loop's rate; returns that rate."""
    samples = log.samples()
    assert samples and log.bad == 0
    for r in samples:
        check_fields(r.state)
    running = [r.state for r in samples if r.state["mode"] == "running"]
    assert running, "no sample of the running period"
    assert all(s["pose_age"] is not None for s in running), "a pose on every running tick"
    seqs = [s["seq"] for s in running]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), "out of order or duplicated"
    span_s = running[-1]["stamp"] - running[0]["stamp"]
    rate_hz: float = (len(running) - 1) / span_s
    loop_hz = summary["loop_rate_hz"]
    assert abs(rate_hz / loop_hz - 1.0) <= RATE_TOLERANCE, (rate_hz, loop_hz)
    expected = DURATION_S * loop_hz
    assert len(running) >= (1.0 - RATE_TOLERANCE) * expected, (len(running), expected)
    assert running[-1]["t"] >= DURATION_S - 0.05 and span_s >= DURATION_S - 0.5
    ts = [s["t"] for s in running]
    assert all(b >= a for a, b in zip(ts, ts[1:], strict=False)), "t must not go back"
    delays = sorted(r.received_s - r.state["stamp"] for r in samples)
    assert delays[len(delays) // 2] < 0.05, "state must arrive live (median delay < 50 ms)"
    return rate_hz


def finished(summary: dict[str, Any]) -> None:
    assert summary["mode"] == "finished", (summary["reason"], summary["faults"])
    assert summary["duration_s"] == pytest.approx(DURATION_S, abs=0.02)


def test_state_at_loop_rate_and_lateness_as_without_telemetry(spawn: Spawn, tmp_path: Path) -> None:
    on_p99: list[float] = []
    off_p99: list[float] = []
    rates: list[float] = []
    for pair in range(PAIRS):
        port = free_port()
        with StateLog(port) as log:
            on = spawn(*sim_args(tmp_path, port, DURATION_S, "--no-record"), name=f"on{pair}")
            off = spawn(*sim_args(tmp_path, None, DURATION_S, "--no-record"), name=f"off{pair}")
            s_on, s_off = on.summary(), off.summary()
        finished(s_on)
        finished(s_off)
        rates.append(check_rate(log, s_on))
        on_p99.append(s_on["lateness_p99_s"])
        off_p99.append(s_off["lateness_p99_s"])
    on_best, off_best = min(on_p99), min(off_p99)
    allowed = max(LATENESS_RATIO * off_best, off_best + LATENESS_FLOOR_S)
    print(f"rates {rates}; lateness p99 on {on_p99}, off {off_p99}")
    assert on_best <= allowed, f"p99 lateness on {on_p99} vs off {off_p99} (allowed {allowed})"


def test_slow_subscriber_does_not_change_overruns(spawn: Spawn, tmp_path: Path) -> None:
    port = free_port()
    with StateLog(port, sleep_s=0.05) as slow:
        on = spawn(*sim_args(tmp_path, port, DURATION_S, "--no-record"), name="slow")
        off = spawn(*sim_args(tmp_path, None, DURATION_S, "--no-record"), name="off")
        s_on, s_off = on.summary(), off.summary()
        received = len(slow.samples())
    finished(s_on)
    finished(s_off)
    published = DURATION_S * s_on["loop_rate_hz"]
    # the subscriber really was slow: it took at most ~20 samples/s of the 100 published
    assert 0 < received < 0.5 * published, received
    assert abs(s_on["loop_rate_hz"] - s_off["loop_rate_hz"]) < 0.01 * s_off["loop_rate_hz"]
    print(
        f"overruns with slow subscriber {s_on['overruns']}, without telemetry {s_off['overruns']}"
    )
    # A subscriber that held the loop up would overrun nearly every tick it blocked (it
    # sleeps 50 ms a sample: well over a hundred in 8 s); a host stall gives one run an
    # overrun or two the other did not see (a clean clone's CI once: 1 against 0), and a
    # bad minute of the host many in both (CI once: 15 against 12), so the allowance grows
    # with what the run without telemetry saw.
    allowed = 2 * s_off["overruns"] + HOST_STALL_OVERRUNS
    assert s_on["overruns"] <= allowed, (s_on["overruns"], s_off["overruns"])
