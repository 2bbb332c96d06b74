"""How many robots ``qbotctl record`` keeps up with: N x rate synthetic states through zenoh.

``python -m qbotd.recording.fleetbench [--robots 1,2,4,8,16,32] [--rate-hz 100]
[--seconds 3] [--json]``: for each N, one zenoh peer session on a free loopback port puts
N robots' state messages (``qbot/bench<i>/state``, the daemon's encoding) on absolute
deadlines at the rate, and a second session subscribes to ``qbot/*/state`` as ``qbotctl
record`` does and feeds a :class:`qbotd.recording.fleet.FleetRecorder` writing to a
temporary file. One line per N: states sent and written per second, missed (lost between
the sessions), dropped (by the recorder's queue), the writer's file size, and whether it
kept up (nothing dropped, at most 0.1 % missed; ``late``, the periods the publisher
woke a period late or more, says how hard the machine was pressed). Both sessions share
this process (and its GIL): the figure is a lower bound of what the recorder alone takes.
Not run by the tests.
"""

from __future__ import annotations

import argparse
import json
import socket
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import msgpack
import zenoh

from qbotd.recording.fleet import FleetRecorder
from qbotd.telemetry import ZenohSettings, make_zenoh_config

__all__ = ["BenchRow", "bench_one", "main"]

_SETTLE_S: Final = 5.0  # the longest wait for the subscriber to be seen
_MISSED_OK: Final = 1e-3


@dataclass(frozen=True, slots=True)
class BenchRow:
    """One N's figures (rates in states per second)."""

    robots: int
    rate_hz: float
    sent_hz: float
    written_hz: float
    missed: int
    dropped: int
    late_ticks: int
    file_mb: float
    kept_up: bool


def _free_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{sock.getsockname()[1]}"


def _message(seq: int, stamp_s: float) -> bytes:
    packed: bytes = msgpack.packb({
        "seq": seq, "t": seq * 0.01, "stamp": stamp_s, "pose": [0.4, 0.0, 1.57],
        "nominal": [0.4, 0.0, 1.57], "error": [0.001, -0.002, 0.003], "u": [0.35, 0.7],
        "mode": "running", "gains": [0.0] * 6, "pose_age": 0.004, "lateness": 1e-4,
        "compute": 2e-4, "pose_measured": [0.4, 0.0, 1.57],
    }, use_bin_type=True)  # fmt: skip
    return packed


def _matching(publisher: zenoh.Publisher) -> bool:
    status: Any = publisher.matching_status
    return bool(getattr(status, "matching", status))


def _publish(pubs: list[zenoh.Publisher], rate_hz: float, seconds: float) -> tuple[int, int]:
    """Put one state per robot per period for ``seconds``: (sent, periods woken late)."""
    period_s = 1.0 / rate_hz
    start = time.monotonic()
    sent = late = 0
    for k in range(round(seconds * rate_hz)):
        deadline = start + k * period_s
        wait_s = deadline - time.monotonic()
        if wait_s > 0:
            time.sleep(wait_s)
        elif wait_s < -period_s:
            late += 1
        now = time.monotonic()
        for pub in pubs:
            pub.put(_message(k, now))
            sent += 1
    return sent, late


def bench_one(robots: int, rate_hz: float, seconds: float, directory: Path) -> BenchRow:
    """Publish ``robots`` x ``rate_hz`` states for ``seconds`` into a recorder; its figures."""
    endpoint = _free_endpoint()
    publisher = zenoh.open(make_zenoh_config(ZenohSettings(listen=(endpoint,))))
    subscriber = zenoh.open(make_zenoh_config(ZenohSettings(connect=(endpoint,)), client=True))
    out = directory / f"fleet{robots}.rrd"
    recorder = FleetRecorder(out)
    try:
        recorder.start()
        feed = recorder.feed
        sub = subscriber.declare_subscriber(
            "qbot/*/state", lambda s: feed(str(s.key_expr), s.payload.to_bytes())
        )
        pubs = [publisher.declare_publisher(f"qbot/bench{i}/state") for i in range(robots)]
        deadline = time.monotonic() + _SETTLE_S
        while not all(_matching(p) for p in pubs) and time.monotonic() < deadline:
            time.sleep(0.01)
        began = time.monotonic()
        sent, late = _publish(pubs, rate_hz, seconds)
        elapsed_s = time.monotonic() - began
        time.sleep(0.2)  # the last samples in flight
        sub.undeclare()  # type: ignore[no-untyped-call]
        counters = recorder.close()
    finally:
        recorder.close()
        subscriber.close()  # type: ignore[no-untyped-call]
        publisher.close()  # type: ignore[no-untyped-call]
    written = sum(r.written_states for r in counters.robots)
    missed = sent - sum(r.states for r in counters.robots)
    kept = counters.dropped == 0 and missed <= _MISSED_OK * sent
    return BenchRow(robots, rate_hz, sent / elapsed_s, written / elapsed_s, missed,
                    counters.dropped, late, out.stat().st_size / 1e6, kept)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m qbotd.recording.fleetbench",
                                     description=__doc__.split("\n\n")[0])  # fmt: skip
    parser.add_argument("--robots", default="1,2,4,8,16,32", metavar="N,...")
    parser.add_argument("--rate-hz", type=float, default=100.0)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--json", action="store_true", help="one JSON object per N")
    args = parser.parse_args(argv)
    best = 0.0
    with tempfile.TemporaryDirectory(prefix="qbotd-fleetbench-") as tmp:
        for n in (int(part) for part in args.robots.split(",")):
            row = bench_one(n, args.rate_hz, args.seconds, Path(tmp))
            if row.kept_up:
                best = max(best, n * row.rate_hz)
            if args.json:
                print(json.dumps({f: getattr(row, f) for f in row.__slots__}))
            else:
                print(f"{n:3d} robots x {row.rate_hz:g} Hz: sent {row.sent_hz:7.0f}/s, written "
                      f"{row.written_hz:7.0f}/s, missed {row.missed}, dropped {row.dropped}, "
                      f"late {row.late_ticks}, {row.file_mb:.1f} MB: "
                      f"{'kept up' if row.kept_up else 'BEHIND'}", flush=True)  # fmt: skip
    if not args.json:
        print(f"sustained: {best:.0f} states/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
