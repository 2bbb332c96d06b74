"""qbotctl for many robots: ``status --all``, ``start --all [--at TIME]``, ``stop --all``,
``watch --all`` (and ``start --at`` for one robot). The robots are those whose liveliness
token ``qbot/*/alive`` is visible on any of the endpoints."""

from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Any

from qbotd.cli.qbotctl_format import format_sample, format_status
from qbotd.telemetry import QbotClient, StateSample, TelemetryError, decode_state, to_json
from qbotd.telemetry.fleet import FleetOutcome, default_start_at, start_all, stop_all
from qbotd.telemetry.keys import ROOT, robot_id_from_key

__all__ = ["WATCH_ALL_INTERVAL_MS", "run_fleet", "wants_fleet"]

WATCH_ALL_INTERVAL_MS = 500.0  # watch --all: one block of lines (one per robot) this often


def wants_fleet(args: argparse.Namespace) -> bool:
    """Whether the command is a many-robot form (or a timed start) handled here."""
    return bool(getattr(args, "all", False) or getattr(args, "at", None) is not None)


def _robots(client: QbotClient, args: argparse.Namespace) -> list[str]:
    if not getattr(args, "all", False):
        return [args.id]
    robots = client.alive()
    if not robots:
        if not client.connected():
            raise client.not_connected()
        raise TelemetryError("no robots alive (no qbot/*/alive token on any endpoint)")
    return robots


def _ms(value: float | None) -> str:
    return "n/a" if value is None else f"{value * 1e3:.1f} ms"


def _print_outcome(outcome: FleetOutcome, *, as_json: bool, period_s: float | None) -> int:
    if as_json:
        print(to_json(outcome.to_dict()))
        return 0 if outcome.ok else 1
    for r in outcome.robots:
        if r.ok:
            print(f"{r.robot_id}: {outcome.verb} ok (mode {r.mode})")
        else:
            print(f"qbotctl: {r.robot_id}: {outcome.verb} refused: {r.error}", file=sys.stderr)
    line = f"{outcome.verb} spread: {_ms(outcome.spread_s)} over {len(outcome.robots)} robot(s)"
    if period_s is not None:
        line += f" (one control period, from the measured loop rate: {_ms(period_s)})"
    print(line)
    return 0 if outcome.ok else 1


def _period_s(client: QbotClient, robots: list[str]) -> float | None:
    """One control period, from the robots' measured loop rate (the slowest)."""
    loops = [s.get("loop") for s in client.status_many(robots) if isinstance(s, dict)]
    rates = [loop.get("rate_hz") for loop in loops if isinstance(loop, dict)]
    known = [r for r in rates if isinstance(r, int | float) and r > 0]
    return 1.0 / min(known) if known else None


def _status_all(client: QbotClient, robots: list[str], args: argparse.Namespace) -> int:
    failed = 0
    for robot, status in zip(robots, client.status_many(robots), strict=True):
        if isinstance(status, TelemetryError):
            failed += 1
            if args.json:
                print(to_json({"robot": robot, "error": str(status)}))
            else:
                print(f"qbotctl: {robot}: {status}", file=sys.stderr)
        else:
            print(to_json(status) if args.json else format_status(status))
    return 1 if failed else 0


def _watch_all(client: QbotClient, args: argparse.Namespace) -> int:
    latest: dict[str, StateSample] = {}  # written on zenoh threads under lock, read here
    lock = threading.Lock()

    def on_state(key: str, payload: bytes) -> None:
        robot = robot_id_from_key(key)
        try:
            sample = decode_state(payload)
        except TelemetryError:
            return
        if robot is not None:
            with lock:
                latest[robot] = sample

    sub = client.subscribe_keyed(f"{ROOT}/*/state", on_state)
    interval_ms = args.interval_ms if args.interval_ms is not None else WATCH_ALL_INTERVAL_MS
    start = last_data = time.monotonic()
    shown: dict[str, int] = {}
    blocks = 0
    try:
        while args.seconds is None or time.monotonic() - start < args.seconds:
            time.sleep(interval_ms / 1000.0)
            with lock:
                fresh = {r: s for r, s in latest.items() if shown.get(r) != s.seq}
            if not fresh:
                if time.monotonic() - last_data > client.timeout_s:
                    print(f"qbotctl: error: no state from any robot for {client.timeout_s:g} s",
                          file=sys.stderr)  # fmt: skip
                    return 1
                continue
            last_data = time.monotonic()
            for robot in sorted(fresh):
                s = fresh[robot]
                shown[robot] = s.seq
                if args.json:
                    print(to_json({"robot": robot, **_row(s)}))
                else:
                    print(f"{robot:<10} {format_sample(s)}")
            sys.stdout.flush()
            blocks += 1
            if args.count is not None and blocks >= args.count:
                break
    except KeyboardInterrupt:
        pass
    finally:
        sub.undeclare()
    return 0


def _row(s: StateSample) -> dict[str, Any]:
    return {"seq": s.seq, "t": s.t_s, "pose": s.pose, "error": s.error, "u": s.u, "mode": s.mode}


def run_fleet(client: QbotClient, args: argparse.Namespace, fields: dict[str, object]) -> int:
    """Run a many-robot command; ``fields``: a start's other fields."""
    robots = _robots(client, args)
    match args.command:
        case "status":
            return _status_all(client, robots, args)
        case "watch":
            return _watch_all(client, args)
        case "stop":
            outcome = stop_all(client, robots)
        case "start":
            at_wall_s = args.at if args.at is not None else default_start_at(time.time())
            outcome = start_all(client, robots, at_wall_s=at_wall_s, fields=fields)
        case _:
            raise TelemetryError(f"{args.command} has no --all form")
    return _print_outcome(outcome, as_json=args.json, period_s=_period_s(client, robots))
