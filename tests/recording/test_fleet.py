"""The fleet recorder on its own: a burst past its queue, bad payloads, the robots filter."""

from __future__ import annotations

import math
import random
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from qbotd.recording import RecordingError
from qbotd.recording.fleet import FleetRecorder
from qbotd.recording.fleet_blueprint import make_fleet_blueprint
from qbotd.recording.fleet_decode import decode_event
from qbotd.runtime.records import Event, TickRecord
from qbotd.telemetry import TelemetryError
from qbotd.telemetry.schema import encode_event, encode_tick
from tests.recording.fleet_read import blueprint_views, read_fleet


def _state(seq: int) -> bytes:
    return encode_tick(TickRecord(
        seq=seq, t_s=seq * 0.01, stamp_s=100.0 + seq * 0.01, pose=(seq * 1e-3, 0.5, 0.0),
        nominal=(0.0, 0.5, 0.0), error=(seq * 1e-3, 0.0, 0.0), u=(0.1, 0.2), mode="running",
        gains=(0.0,) * 6, pose_age_s=0.0, lateness_s=0.0, compute_s=0.0,
    ))  # fmt: skip


def test_a_burst_past_the_queue_drops_the_oldest_and_counts_per_robot(tmp_path: Path) -> None:
    out = tmp_path / "burst.rrd"
    recorder = FleetRecorder(out, queue_size=100)
    recorder.open()  # no writer thread: the whole burst waits in the queue
    for seq in range(250):
        recorder.feed("qbot/a/state", _state(seq))
    recorder.feed("qbot/b/event", encode_event(Event("running", 101.0, "run started", 0.0)))
    recorder.feed("qbot/b/state", b"\xc1 not msgpack")
    recorder.feed("qbot/b/event", b"\x80")  # an empty map: no kind
    recorder.feed("qbot/a/b/state", _state(0))  # not a robot's key
    recorder.feed("qbot/a/status", _state(0))
    recorder.feed("qbot/a/mystate", _state(0))
    counters = recorder.close()

    a, b = counters.robots
    assert (a.robot_id, a.states, a.written_states) == ("a", 250, 97)
    assert a.dropped == 153 and a.missed == 0  # the oldest went: seq 0..152
    assert (b.robot_id, b.states, b.events, b.written_events, b.bad, b.dropped) == (
        "b", 1, 2, 1, 2, 0)  # fmt: skip
    assert counters.bad_keys == 3 and counters.dropped == 153 and counters.failure is None

    rrd = read_fleet(out)
    assert [s[0] for s in rrd.columns["robots/a/pose"]["seq"]] == list(range(153, 250))
    assert all(rrd.rows[f"robots/a/{e}"] == 97 for e in ("pose", "reference", "error", "u"))
    assert rrd.rows["robots/b/events"] == 1 and "robots/b/pose" not in rrd.rows
    assert rrd.columns["robots/b/events"]["TextLog:text"] == [["[running] run started"]]
    assert {"robots/a/error", "robots/a/pose", "robots/b/u"} <= rrd.static
    # the layout, sent again as each robot appeared: the xy view and events, + 2 plots each
    assert blueprint_views(out) == [2, 4, 6]


def test_the_writer_thread_drains_in_batches_and_counts_seq_gaps(tmp_path: Path) -> None:
    out = tmp_path / "gaps.rrd"
    recorder = FleetRecorder(out, robots=frozenset({"a"}), queue_size=10_000,
                             flush_period_s=0.01)  # fmt: skip
    recorder.start()
    kept = [seq for seq in range(3000) if seq % 100 != 7]  # 30 lost upstream
    for seq in kept:
        recorder.feed("qbot/a/state", _state(seq))
        recorder.feed("qbot/c/state", _state(seq))  # not asked for: ignored
    counters = recorder.close()
    (a,) = counters.robots
    assert (a.states, a.written_states, a.missed, a.dropped) == (2970, 2970, 30, 0)
    assert read_fleet(out).rows["robots/a/u"] == 2970


def test_events_decode_or_say_why() -> None:
    ev = decode_event(encode_event(Event("fault", 3.0, "geofence", 1.5)))
    assert ev == Event("fault", 3.0, "geofence", 1.5)
    for bad in (Event("x", math.nan, "d"), Event("x", 1.0, 7)):  # type: ignore[arg-type]
        with pytest.raises(TelemetryError):
            decode_event(encode_event(bad))


def test_limits_are_checked_and_the_layout_has_a_column_per_robot(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="queue_size"):
        FleetRecorder(tmp_path / "x.rrd", queue_size=0)
    with pytest.raises(RecordingError, match="flush_period_s"):
        FleetRecorder(tmp_path / "x.rrd", flush_period_s=0.0)
    assert _layout([]) == [[("Spatial2DView", "/robots"), ("TextLogView", "/robots")]]
    assert _layout(["qbot1", "qbot2"])[1:] == [
        [("TimeSeriesView", "/robots/qbot1/error"), ("TimeSeriesView", "/robots/qbot1/u")],
        [("TimeSeriesView", "/robots/qbot2/error"), ("TimeSeriesView", "/robots/qbot2/u")],
    ]


def _layout(robots: list[str]) -> list[list[tuple[str, str]]]:
    """The blueprint's columns, each as its views' (kind, origin)."""
    root: Any = make_fleet_blueprint(robots).root_container
    return [[(type(v).__name__, str(v.origin)) for v in column.contents]
            for column in root.contents]  # fmt: skip


def test_garbage_is_counted_as_bad_and_the_recording_goes_on(tmp_path: Path) -> None:
    rng = random.Random(14)
    good = _state(0)
    recorder = FleetRecorder(tmp_path / "garbage.rrd", flush_period_s=0.01)
    recorder.start()
    for i in range(400):  # random bytes, cut and flipped messages, then one good state
        junk = bytearray(good[: rng.randrange(len(good))])
        if junk and i % 2:
            junk[rng.randrange(len(junk))] ^= 1 << rng.randrange(8)
        recorder.feed("qbot/a/state" if i % 3 else "qbot/a/event",
                      bytes(junk) if i % 4 else rng.randbytes(rng.randrange(64)))  # fmt: skip
    recorder.feed("qbot/a/state", _state(1))
    counters = recorder.close()
    (a,) = counters.robots
    assert counters.failure is None and a.dropped == 0 and a.written_states >= 1
    assert a.bad + a.written_states + a.written_events == 401


def test_samples_racing_the_close_are_written_or_counted_as_after_close(tmp_path: Path) -> None:
    """zenoh calls a callback after its subscription is undeclared: every sample counted as
    received is written, and those that come after close are only counted (this race once
    left ``qbotctl record`` a state "dropped" under load)."""
    most = 50_000  # a feeder's; the queue holds all four's, so none is dropped for room
    recorder = FleetRecorder(tmp_path / "race.rrd", queue_size=4 * most, flush_period_s=0.01)
    recorder.start()
    payload, stop = _state(0), threading.Event()
    fed = [0] * 4

    def feed(i: int) -> None:  # one of zenoh's threads, until after the close
        robot = f"qbot/r{i}/state"
        while not stop.is_set() and fed[i] < most:
            recorder.feed(robot, payload)
            fed[i] += 1
            if fed[i] % 50 == 0:
                time.sleep(0.001)  # about 50 a ms: the writer keeps up, even on a busy machine

    feeders = [threading.Thread(target=feed, args=(i,)) for i in range(4)]
    for t in feeders:
        t.start()
    time.sleep(0.2)
    counters = recorder.close()
    time.sleep(0.05)  # the feeders go on past the close, as zenoh's late callbacks do
    stop.set()
    for t in feeders:
        t.join(10.0)
    assert len(counters.robots) == 4 and counters.failure is None
    assert counters.dropped == 0 and all(r.dropped == 0 for r in counters.robots), counters
    received = sum(r.states for r in counters.robots)
    assert received == sum(r.written_states for r in counters.robots) > 0
    late = recorder.counters().after_close
    assert late > 0 and received + late == sum(fed)  # nothing fed is unaccounted for
