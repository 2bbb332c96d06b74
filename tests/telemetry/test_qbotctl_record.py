"""qbotctl record as a subprocess against three real daemons on the plant over real zenoh."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from qbotd.cli import qbotctl_record
from qbotd.cli.qbotctl import build_parser
from qbotd.recording import fleet
from tests.recording.fleet_read import blueprint_views, read_fleet
from tests.telemetry.live import LiveDaemon

SUBSCRIBED_S = 0.4  # the file exists; its subscribers follow within ms
ONE_S = 1.0


def _record(connect: list[str], *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "qbotd.cli.qbotctl", *connect, *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def test_record_three_robots_in_one_file(
    fresh_daemon: Callable[..., LiveDaemon], tmp_path: Path
) -> None:
    robots = [fresh_daemon(daemon__robot_id=f"qbot{i}") for i in (1, 2, 3)]
    every, one = tmp_path / "fleet.rrd", tmp_path / "qbot2.rrd"
    connect = [arg for live in robots for arg in ("--connect", live.endpoint)]
    recording = _record(connect, "--json", "record", "--out", str(every))  # until SIGTERM
    only = _record(connect, "record", "--out", str(one), "--robots", "qbot2",
                   "--duration", str(ONE_S))  # fmt: skip
    with robots[1].client() as client:  # a run on qbot2: its mode changes are events
        assert robots[1].wait_for(lambda: every.exists() and one.exists(), 10.0)
        time.sleep(SUBSCRIBED_S)
        assert client.command("qbot2", "start", {"x0": [0.4, 0.0, 1.5708]}).ok
        robots[1].wait_mode("running")
        assert client.command("qbot2", "stop").ok
    text, why = only.communicate(timeout=30)
    assert only.returncode == 0, why
    recording.send_signal(signal.SIGTERM)
    stdout, stderr = recording.communicate(timeout=30)
    assert recording.returncode == 0, stderr

    report = json.loads(stdout)
    by_id = {r["robot_id"]: r for r in report["robots"]}
    # dropped: 0, loaded or not; samples zenoh hands over after the subscriptions closed
    # (a lagging receive thread) are after_close, not dropped (they once were, in CI)
    assert sorted(by_id) == ["qbot1", "qbot2", "qbot3"] and report["dropped"] == 0, report
    assert report["after_close"] >= 0 and report["failure"] is None
    assert report["dropped"] == sum(r["dropped"] for r in by_id.values())
    rrd = read_fleet(every)
    for robot, r in by_id.items():
        # missed (lost on the way: the daemons publish with congestion control DROP) is 0 on
        # a quiet machine and a few % on one loaded by parallel tests
        assert r["bad"] == 0 and r["missed"] <= 0.25 * r["states"], r
        # about 100 a second at 100 Hz; how many is the machine's load, not this test's subject
        assert r["states"] >= 10, r
        for entity in ("pose", "reference", "error", "u"):
            assert rrd.rows[f"robots/{robot}/{entity}"] == r["written_states"]
        assert r["states"] - r["dropped"] <= r["written_states"] <= r["states"], r
        seqs = [s[0] for s in rrd.columns[f"robots/{robot}/pose"]["seq"]]
        span = seqs[-1] - seqs[0] + 1
        assert seqs == sorted(seqs) and 0 <= span - len(seqs) - r["missed"] <= r["dropped"]
        stamps = rrd.columns[f"robots/{robot}/error"]["stamp"]
        assert stamps == sorted(stamps)  # on the daemons' monotonic stamps
    assert by_id["qbot2"]["events"] >= 2  # the start's and the stop's
    assert rrd.rows["robots/qbot2/events"] == by_id["qbot2"]["written_events"]
    assert "robots/qbot1/events" not in rrd.rows
    assert max(blueprint_views(every)) == 2 + 2 * 3  # the xy view, events, 2 plots a robot

    assert "recorded 1 robot(s)" in text and "  qbot2: received " in text, text
    assert "dropped 0" in text and "qbot1" not in text
    assert {e.split("/")[1] for e in read_fleet(one).rows} == {"qbot2"}


def test_a_signal_ends_the_wait_and_the_handlers_are_put_back() -> None:
    before = signal.getsignal(signal.SIGTERM)
    timer = threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    began = time.monotonic()
    qbotctl_record.wait_for_stop(None)
    timer.join()
    assert time.monotonic() - began < 5.0 and signal.getsignal(signal.SIGTERM) is before
    qbotctl_record.wait_for_stop(0.01)  # and a duration ends it too


def test_the_parser_default_queue_is_the_recorder_s() -> None:
    assert qbotctl_record.DEFAULT_QUEUE == fleet.DEFAULT_QUEUE


def test_the_record_flags_parse_and_bad_ones_say_why(capsys: pytest.CaptureFixture[str]) -> None:
    parser = build_parser()
    args = parser.parse_args(["record", "--out", "f.rrd", "--robots", "qbot1, qbot2",
                              "--queue", "5", "--duration", "2", "--json"])  # fmt: skip
    assert (args.out, args.robots, args.queue, args.duration, args.json) == (
        Path("f.rrd"), frozenset({"qbot1", "qbot2"}), 5, 2.0, True)  # fmt: skip
    assert parser.parse_args(["--json", "record", "--out", "f.rrd"]).json
    assert not parser.parse_args(["record", "--out", "f.rrd"]).json
    for bad, why in (
        (["--robots", "a/b"], "robot id 'a/b'"),
        (["--robots", ","], "at least one"),
        (["--queue", "0"], "must be >= 1"),
        (["--queue", "x"], "not an integer"),
        (["--duration", "-1"], "--duration"),
    ):
        with pytest.raises(SystemExit):
            parser.parse_args(["record", "--out", "f.rrd", *bad])
        assert why in capsys.readouterr().err
