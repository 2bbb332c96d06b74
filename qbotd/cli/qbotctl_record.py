"""``qbotctl record``: every robot's state and events into one Rerun recording, until stopped.

Subscribes to ``qbot/*/state`` and ``qbot/*/event`` (or only the ``--robots`` given), so
robots are recorded as they appear, and hands each sample to a
:class:`qbotd.recording.fleet.FleetRecorder`. Ends on SIGINT, SIGTERM or ``--duration``:
the subscriptions go first, then the recorder writes what waits and closes the file, and
one line per robot says what was received, written, missed (seq gaps), bad and dropped
(``--json``: one object, ``{"out", "duration_s", "robots": [...], "bad_keys", "dropped",
"failure", "after_close"}``; ``after_close``: samples zenoh delivered after the
subscriptions ended, not recorded).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from dataclasses import asdict
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, Final

import zenoh

from drivers.cliargs import int_at_least, positive
from qbotd.telemetry import RobotKeys, TelemetryError, ZenohSettings, make_zenoh_config, to_json
from qbotd.telemetry.diagnose import connected, endpoints_of, not_connected
from qbotd.telemetry.keys import ROOT
from qbotd.telemetry.sessions import open_sessions

if TYPE_CHECKING:
    from qbotd.recording.fleet import FleetCounters, FleetRecorder

__all__ = ["DEFAULT_QUEUE", "add_record_parser", "run_record", "wait_for_stop"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# qbotd.recording.fleet.DEFAULT_QUEUE (tests/telemetry/test_qbotctl_record.py holds them
# equal): that module, Rerun with it, is imported only when recording, so that the other
# commands start as fast as before
DEFAULT_QUEUE: Final = 16384


def _robot_ids(text: str) -> frozenset[str]:
    ids = [part.strip() for part in text.split(",") if part.strip()]
    if not ids:
        raise argparse.ArgumentTypeError("--robots needs at least one robot id")
    try:
        return frozenset(RobotKeys(robot).robot_id for robot in ids)
    except TelemetryError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_record_parser(sub: Any) -> None:
    """Add ``record`` to qbotctl's subcommands (``sub``: its subparsers)."""
    record = sub.add_parser("record", help="record every robot's state and events to one .rrd")
    record.add_argument("--out", type=Path, required=True, metavar="FILE.rrd",
                        help="the Rerun recording to write (overwritten)")  # fmt: skip
    record.add_argument("--duration", type=positive, metavar="S",
                        help="stop after S seconds (default: at SIGINT or SIGTERM)")  # fmt: skip
    record.add_argument("--robots", type=_robot_ids, metavar="ID,...",
                        help="record only these robots (default: all that appear)")  # fmt: skip
    record.add_argument("--queue", type=int_at_least(1), default=DEFAULT_QUEUE, metavar="N",
                        help=f"samples waiting for the writer before the oldest are dropped "
                        f"(default {DEFAULT_QUEUE})")  # fmt: skip
    # also after the subcommand; SUPPRESS keeps a --json given before it
    record.add_argument("--json", action="store_true", default=argparse.SUPPRESS,
                        help="print the summary as one JSON object")  # fmt: skip


def _keys(robots: frozenset[str] | None) -> list[str]:
    if robots is None:
        return [f"{ROOT}/*/state", f"{ROOT}/*/event"]
    return [key for r in sorted(robots) for key in (RobotKeys(r).state, RobotKeys(r).event)]


def _report(counters: FleetCounters, out: Path, duration_s: float, *, as_json: bool) -> None:
    if as_json:
        body = {"out": str(out), "duration_s": round(duration_s, 3),
                "robots": [asdict(r) for r in counters.robots], "bad_keys": counters.bad_keys,
                "dropped": counters.dropped, "failure": counters.failure,
                "after_close": counters.after_close}  # fmt: skip
        print(to_json(body))
        return
    print(f"recorded {len(counters.robots)} robot(s) to {out} in {duration_s:.1f} s")
    for r in counters.robots:
        print(f"  {r.robot_id}: received {r.states} states, {r.events} events; written "
              f"{r.written_states} + {r.written_events}; missed {r.missed}, bad {r.bad}, "
              f"dropped {r.dropped}")  # fmt: skip
    if counters.bad_keys:
        print(f"  samples on keys of no robot: {counters.bad_keys}")
    if counters.after_close:
        print(f"  samples after the end, not recorded: {counters.after_close}")


def wait_for_stop(duration_s: float | None) -> None:
    """Until ``duration_s`` passed (None: for good) or SIGINT/SIGTERM came (the handlers,
    only setting a flag, are in place meanwhile; the previous ones are put back)."""
    stop = threading.Event()

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    previous = [signal.signal(s, on_signal) for s in _SIGNALS]
    try:
        end = None if duration_s is None else time.monotonic() + duration_s
        while not stop.is_set():
            left = 1.0 if end is None else end - time.monotonic()
            if left <= 0:
                break
            stop.wait(min(left, 1.0))
    finally:
        for s, handler in zip(_SIGNALS, previous, strict=True):
            signal.signal(s, handler)


def run_record(args: argparse.Namespace, settings: ZenohSettings) -> int:
    """``qbotctl record``: 0 when states were recorded, 1 when none came or writing failed."""
    from qbotd.recording.errors import RecordingError
    from qbotd.recording.fleet import FleetRecorder

    config = make_zenoh_config(settings, client=True)
    # a zenoh client keeps one connection: one session per --connect endpoint in client mode
    sessions, unreachable = open_sessions(settings, config, endpoints_of(config, "connect"))
    for why in unreachable:
        print(f"qbotctl: warning: {why}", file=sys.stderr)
    try:
        if not any(connected(session) for session in sessions):
            raise not_connected(endpoints_of(config, "connect"))
        recorder = FleetRecorder(args.out, robots=args.robots, queue_size=args.queue)
        try:
            recorder.start()
        except RecordingError as exc:
            print(f"qbotctl: error: {exc}", file=sys.stderr)
            return 1
        began = time.monotonic()
        counters = _record(sessions, recorder, args)
        _report(counters, args.out, time.monotonic() - began, as_json=args.json)
    finally:
        for session in sessions:
            session.close()  # type: ignore[no-untyped-call]
    if counters.failure is not None:
        print(f"qbotctl: error: writing {args.out} failed: {counters.failure}", file=sys.stderr)
        return 1
    if not any(r.written_states for r in counters.robots):
        print("qbotctl: error: no state from any robot", file=sys.stderr)
        return 1
    return 0


def _record(
    sessions: list[zenoh.Session], recorder: FleetRecorder, args: argparse.Namespace
) -> FleetCounters:
    """Subscribe, wait for the end, unsubscribe, then close the recorder (whatever failed)."""
    feed = recorder.feed

    def on_sample(sample: zenoh.Sample) -> None:  # on zenoh's threads
        feed(str(sample.key_expr), sample.payload.to_bytes())

    subs: list[zenoh.Subscriber[None]] = []
    try:
        for key in _keys(args.robots):
            subs.extend(session.declare_subscriber(key, on_sample) for session in sessions)
        wait_for_stop(args.duration)
    finally:
        for sub in subs:  # no sample comes in after this: the counts are final at close
            sub.undeclare()  # type: ignore[no-untyped-call]
        counters = recorder.close()
    return counters
