"""A plain zenoh publisher of state-sized messages: the yardstick of the telemetry benchmark.

``python -m qbotd.telemetry.benchpub --listen ENDPOINT --key KEY --rate-hz 100 --seconds S``
listens on ENDPOINT, prints ``ready`` once its publisher is declared, then publishes one
state message (the daemon's encoding, a representative tick) every period on absolute
deadlines: the stamp is ``time.monotonic()`` taken just before the message is encoded and
put, with the same QoS as the daemon's state (DROP, express, priority DATA).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence

import zenoh

from qbotd.runtime.records import TickRecord
from qbotd.telemetry.schema import encode_tick

__all__ = ["main", "sample_tick"]


def sample_tick(seq: int, stamp_s: float) -> TickRecord:
    """A tick like one of a running daemon (all fields finite, the same encoded size)."""
    return TickRecord(
        seq=seq,
        t_s=seq * 0.01,
        stamp_s=stamp_s,
        pose=(0.4012345, 0.0123456, 1.5712345),
        nominal=(0.4, 0.0, math.pi / 2),
        error=(0.0012345, 0.0123456, 0.0004345),
        u=(0.3490658, 0.6981317),
        mode="running",
        gains=(1.1, 0.2, 0.3, 0.4, 2.5, 0.6),
        pose_age_s=0.0043,
        lateness_s=0.00012,
        compute_s=0.00031,
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m qbotd.telemetry.benchpub")
    parser.add_argument("--listen", required=True)
    parser.add_argument("--key", required=True)
    parser.add_argument("--rate-hz", type=float, default=100.0)
    parser.add_argument("--seconds", type=float, required=True)
    args = parser.parse_args(argv)
    config = {
        "mode": "peer",
        "listen": {"endpoints": [args.listen]},
        "connect": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    session = zenoh.open(zenoh.Config.from_json5(json.dumps(config)))
    publisher = session.declare_publisher(
        args.key,
        congestion_control=zenoh.CongestionControl.DROP,
        priority=zenoh.Priority.DATA,
        express=True,
    )
    print("ready", flush=True)
    period_s = 1.0 / args.rate_hz
    start_s = time.monotonic()
    count = int(args.seconds * args.rate_hz)
    for k in range(count):
        remaining_s = start_s + k * period_s - time.monotonic()
        if remaining_s > 0.0:
            time.sleep(remaining_s)
        stamp_s = time.monotonic()
        publisher.put(encode_tick(sample_tick(k, stamp_s)))
    publisher.undeclare()  # type: ignore[no-untyped-call]
    session.close()  # type: ignore[no-untyped-call]
    return 0


if __name__ == "__main__":
    sys.exit(main())
