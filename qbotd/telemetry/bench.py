"""Telemetry benchmarks against a running daemon: state latency beside a plain zenoh
publisher, and a command flood beside the loop's tick rate.

``state_latency`` subscribes, in one session, to the daemon's ``qbot/<id>/state`` and to a
plain publisher (:mod:`qbotd.telemetry.benchpub`, its own process, the same payload and
rate, the stamp taken just before encode and put) and measures stamp-to-callback latency
of both on CLOCK_MONOTONIC, which every process on the host shares.
``command_flood`` (:mod:`qbotd.telemetry.flood`) sends commands at a fixed rate and reads
the daemon's loop from its status before and after. ``python -m qbotd.telemetry.bench
[--json]`` runs both against a ``qbotd sim`` it starts on a free loopback port.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import msgpack
import numpy as np
import zenoh

from qbotd.telemetry.flood import CommandFlood, command_flood, session_to, status_of
from qbotd.telemetry.keys import RobotKeys

__all__ = ["CommandFlood", "LatencyBench", "command_flood", "state_latency"]

WARMUP_S: Final = 0.5


@dataclass(frozen=True, slots=True)
class LatencyBench:
    """Stamp-to-subscriber latency, seconds: the daemon's state and a plain publisher's."""

    seconds: float
    daemon_samples: int
    plain_samples: int
    daemon_p50_s: float
    daemon_p99_s: float
    plain_p50_s: float
    plain_p99_s: float
    ratio_p50: float
    ratio_p99: float


class _Latencies:
    """Receive time minus stamp, per sample (zenoh threads append; read after undeclare)."""

    def __init__(self, not_before_s: float) -> None:
        self.values: list[float] = []
        self._not_before_s = not_before_s

    def __call__(self, sample: zenoh.Sample) -> None:
        now_s = time.monotonic()
        stamp = msgpack.unpackb(sample.payload.to_bytes())["stamp"]
        if stamp >= self._not_before_s:
            self.values.append(now_s - stamp)


def _p(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def _free_endpoint() -> str:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{sock.getsockname()[1]}"


def state_latency(endpoint: str, robot_id: str, seconds: float) -> LatencyBench:
    """Latency p50/p99 of ``robot_id``'s state at ``endpoint`` and of a plain publisher."""
    plain_endpoint = _free_endpoint()
    plain_key = f"{RobotKeys(robot_id).base}/bench/plain"
    pub = subprocess.Popen(
        [sys.executable, "-m", "qbotd.telemetry.benchpub", "--listen", plain_endpoint,
         "--key", plain_key, "--seconds", str(seconds + 2 * WARMUP_S + 1.0)],
        stdout=subprocess.PIPE, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        assert pub.stdout is not None
        pub.stdout.readline()  # "ready"
        session = session_to(endpoint, plain_endpoint)
        try:
            begin_s = time.monotonic() + WARMUP_S
            daemon, plain = _Latencies(begin_s), _Latencies(begin_s)
            subs = [
                session.declare_subscriber(RobotKeys(robot_id).state, daemon),
                session.declare_subscriber(plain_key, plain),
            ]
            time.sleep(WARMUP_S + seconds)
            for sub in subs:
                sub.undeclare()  # type: ignore[no-untyped-call]
        finally:
            session.close()  # type: ignore[no-untyped-call]
    finally:
        pub.kill()
        pub.wait(5.0)
    d, p = list(daemon.values), list(plain.values)
    d50, d99, p50, p99 = _p(d, 50), _p(d, 99), _p(p, 50), _p(p, 99)
    return LatencyBench(seconds, len(d), len(p), d50, d99, p50, p99, d50 / p50, d99 / p99)


def _wait_running(endpoint: str, robot_id: str, timeout_s: float) -> None:
    session = session_to(endpoint)
    try:
        deadline_s = time.monotonic() + timeout_s
        while (left_s := deadline_s - time.monotonic()) > 0.0:
            if status_of(session, robot_id, timeout_s=left_s)["mode"] == "running":
                return
            time.sleep(0.2)
    except TimeoutError:
        pass  # no status at all within the time: said below
    finally:
        session.close()  # type: ignore[no-untyped-call]
    raise TimeoutError(f"the daemon at {endpoint} was not running within {timeout_s:g} s")


def _print(latency: LatencyBench, flood: CommandFlood, *, as_json: bool) -> None:
    if as_json:
        flood_map = {**dataclasses.asdict(flood), "refused": flood.refused}
        result = {"state_latency": dataclasses.asdict(latency), "command_flood": flood_map}
        print(json.dumps(result))
        return
    l_, f = latency, flood
    print(f"state latency p50 {l_.daemon_p50_s * 1e6:.0f} us (plain {l_.plain_p50_s * 1e6:.0f})"
          f" ratio {l_.ratio_p50:.2f}; p99 {l_.daemon_p99_s * 1e6:.0f} us (plain "
          f"{l_.plain_p99_s * 1e6:.0f}) ratio {l_.ratio_p99:.2f}")
    print(f"flood {f.sent} sent at {f.rate_hz:g}/s: {f.answered} answered, {f.rate_limited} "
          f"rate limited, {f.refused_other} refused, {f.accepted} ok; loop "
          f"{f.tick_rate_hz:.1f} ticks/s, {f.overruns} overruns, mode {f.mode_after}")


def main(argv: Sequence[str] | None = None) -> int:
    import argparse
    import os
    import signal
    import tempfile

    parser = argparse.ArgumentParser(prog="python -m qbotd.telemetry.bench")
    parser.add_argument("--seconds", type=float, default=8.0, help="per measurement, s")
    parser.add_argument("--flood-hz", type=float, default=1000.0)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--endpoint", help="measure the daemon running there instead")
    parser.add_argument("--config", help="qbotd sim --config (e.g. [telemetry] keys)")
    args = parser.parse_args(argv)
    if args.endpoint:
        _wait_running(args.endpoint, "qbot", 30.0)
        latency = state_latency(args.endpoint, "qbot", args.seconds)
        flood = command_flood(args.endpoint, "qbot", args.flood_hz, args.seconds)
        _print(latency, flood, as_json=args.json)
        return 0
    endpoint = _free_endpoint()
    extra = ["--config", os.path.abspath(args.config)] if args.config else []
    with tempfile.TemporaryDirectory() as cwd:
        sim = subprocess.Popen(
            [sys.executable, "-m", "qbotd", "sim", "--zenoh-listen", endpoint, "--json",
             "--duration", str(min(27.0, 2 * args.seconds + 8.0)), *extra],
            cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
        try:
            _wait_running(endpoint, "qbot", 30.0)
            latency = state_latency(endpoint, "qbot", args.seconds)
            flood = command_flood(endpoint, "qbot", args.flood_hz, args.seconds)
        finally:
            os.killpg(sim.pid, signal.SIGTERM)
            sim.wait(10.0)
    _print(latency, flood, as_json=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
