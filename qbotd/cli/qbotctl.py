"""qbotctl: a command-line client for qbotd over zenoh (list, status, start, stop, load, watch).

Every robot at once: ``status --all``, ``start --all [--at TIME]``, ``stop --all``,
``watch --all`` (qbotd.cli.qbotctl_fleet); several ``--connect`` endpoints all count.

Exit status: 0 done, 1 no daemon answered / command refused / no data, 2 bad arguments.
Errors say what failed: nothing listening at the endpoint, credentials refused, access
denied by the daemon's access control, or no daemon with that robot id.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

from drivers.cliargs import pose, pose_argv, positive
from qbotd.cli.qbotctl_fleet import run_fleet, wants_fleet
from qbotd.cli.qbotctl_format import format_sample, format_status
from qbotd.cli.qbotctl_record import add_record_parser, run_record
from qbotd.telemetry import (
    DEFAULT_ENDPOINT,
    DEFAULT_ROBOT_ID,
    CommandReply,
    QbotClient,
    RobotKeys,
    StateSample,
    TelemetryError,
    ZenohSettings,
    decode_state,
    to_json,
)
from qbotd.telemetry.endpoints import connect_endpoint
from qbotd.telemetry.fleet import parse_start_at

__all__ = ["main"]

EPILOG = """examples:
  qbotctl list
  qbotctl status --json
  qbotctl load /var/lib/qbotd/tables/circle_r0.5_T9.npz
  qbotctl start --x0 0.4,0,1.5708
  qbotctl watch --interval-ms 200
  qbotctl --connect tcp/10.0.0.11:7447 --connect tcp/10.0.0.12:7447 list
  qbotctl start --all --at +5          (every robot, trajectory time 0 in 5 s)
  qbotctl stop --all
  qbotctl watch --all
  qbotctl record --out fleet.rrd --duration 60
  qbotctl --config deploy/zenoh/operator.json5 --connect tcp/192.168.1.20:7447 stop
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="qbotctl",
        description="Talk to qbotd daemons over zenoh: find them, read their status, "
        "command them, and watch their state live.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--connect", action="append", metavar="ENDPOINT", type=connect_endpoint,
                        help=f"zenoh endpoint of the daemon or router (default {DEFAULT_ENDPOINT}; "
                        "repeatable; overrides the config file's)")  # fmt: skip
    parser.add_argument("--config", type=Path, metavar="JSON5",
                        help="zenoh config file, e.g. with credentials "
                        "(deploy/zenoh/operator.json5)")  # fmt: skip
    parser.add_argument("--id", default=DEFAULT_ROBOT_ID, help="robot id (default qbot)")
    parser.add_argument("--timeout", type=positive, default=2.0, metavar="S",
                        help="seconds to wait for a daemon to answer (default 2)")  # fmt: skip
    parser.add_argument("--json", action="store_true", help="print JSON (one object per line)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("list", help="robots alive (their liveliness tokens)")
    status = sub.add_parser("status", help="mode, loop statistics, driver health, pose age, table")
    start = sub.add_parser("start", help="start a run")
    start.add_argument("--at", type=_start_at, metavar="TIME",
                       help="trajectory time 0 at this wall-clock instant: +S (seconds from "
                       "now) or an ISO time; with --all the default is the next whole second "
                       "at least 0.5 s ahead")  # fmt: skip
    start.add_argument("--table", help="gain table path on the robot to load first")
    start.add_argument("--x0", type=pose, metavar="X,Y,THETA", help="expected initial pose")
    start.add_argument("--no-check-x0", action="store_true",
                       help="do not refuse to start outside the safe start region")  # fmt: skip
    stop = sub.add_parser("stop", help="stop the run now")
    load = sub.add_parser("load", help="load a gain table (a path on the robot)")
    load.add_argument("table", metavar="PATH")
    watch = sub.add_parser("watch", help="print the live state: t, pose, error, u, mode")
    watch.add_argument("--interval-ms", type=positive, metavar="MS",
                       help="one line (with --all: one per robot) every MS milliseconds "
                       "(default 100; with --all 500)")  # fmt: skip
    watch.add_argument("--seconds", type=positive, metavar="S", help="stop after S seconds")
    watch.add_argument("--count", type=int, metavar="N", help="stop after N lines")
    for command in (status, start, stop, watch):
        command.add_argument("--all", action="store_true",
                             help="every robot alive on the endpoints (not only --id)")  # fmt: skip
    add_record_parser(sub)
    return parser


def _start_at(text: str) -> float:
    try:
        return parse_start_at(text, time.time())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _fail(message: str) -> int:
    print(f"qbotctl: error: {message}", file=sys.stderr)
    return 1


def _print_reply(reply: CommandReply, verb: str, *, as_json: bool) -> int:
    if as_json:
        body = {"ok": reply.ok, "error": reply.error, "mode": reply.mode, "detail": reply.detail}
        print(to_json({"verb": verb, **body}))
    elif reply.ok:
        print(f"{verb}: ok" + (f" (mode {reply.mode})" if reply.mode else ""))
    else:
        print(f"qbotctl: {verb} refused: {reply.error}", file=sys.stderr)
    return 0 if reply.ok else 1


def _watch(client: QbotClient, args: argparse.Namespace) -> int:
    latest: list[StateSample] = []
    bad = [0]
    lock = threading.Lock()

    def on_state(payload: bytes) -> None:
        try:
            sample = decode_state(payload)
        except TelemetryError:
            bad[0] += 1
            return
        with lock:
            latest[:] = [sample]

    sub = client.subscribe(RobotKeys(args.id).state, on_state)
    interval_s = (args.interval_ms or 100.0) / 1000.0
    start = time.monotonic()
    last_seq, lines, last_data = -1, 0, start
    try:
        while args.seconds is None or time.monotonic() - start < args.seconds:
            time.sleep(interval_s)
            with lock:
                sample = latest[0] if latest else None
            if sample is None or sample.seq == last_seq:
                if time.monotonic() - last_data > client.timeout_s:
                    return _fail(f"no state from robot {args.id!r} for {client.timeout_s:g} s")
                continue
            last_seq, last_data = sample.seq, time.monotonic()
            if args.json:
                row = {"seq": sample.seq, "t": sample.t_s, "pose": sample.pose,
                       "error": sample.error, "u": sample.u, "mode": sample.mode}  # fmt: skip
                print(to_json(row))
            else:
                print(format_sample(sample))
            sys.stdout.flush()
            lines += 1
            if args.count is not None and lines >= args.count:
                break
    except KeyboardInterrupt:
        pass
    finally:
        sub.undeclare()
    return 0


def _start_fields(args: argparse.Namespace) -> dict[str, object]:
    fields: dict[str, object] = {}
    if getattr(args, "table", None):
        fields["table"] = args.table
    if getattr(args, "x0", None) is not None:
        fields["x0"] = [args.x0.x_m, args.x0.y_m, args.x0.theta_rad]
    if getattr(args, "no_check_x0", False):
        fields["check_x0"] = False
    return fields


def run(args: argparse.Namespace) -> int:
    settings = ZenohSettings(
        connect=tuple(args.connect) if args.connect else None, config_path=args.config
    )
    if args.command == "record":
        return run_record(args, settings)
    with QbotClient(settings=settings, timeout_s=args.timeout) as client:
        for why in client.unreached:  # the other endpoints are used
            print(f"qbotctl: warning: {why}", file=sys.stderr)
        if wants_fleet(args):
            return run_fleet(client, args, _start_fields(args))
        match args.command:
            case "list":
                robots = client.alive()
                if not robots and not client.connected():
                    raise client.not_connected()
                if args.json:
                    print(to_json({"robots": robots}))
                else:
                    print("\n".join(robots) if robots else "no robots alive")
                return 0 if robots else 1
            case "status":
                status = client.status(args.id)
                print(to_json(status) if args.json else format_status(status))
                return 0
            case "start":
                return _print_reply(client.command(args.id, "start", _start_fields(args)),
                                    "start", as_json=args.json)  # fmt: skip
            case "stop":
                return _print_reply(client.command(args.id, "stop"), "stop", as_json=args.json)
            case "load":
                reply = client.command(args.id, "load", {"table": args.table})
                return _print_reply(reply, "load", as_json=args.json)
            case "watch":
                return _watch(client, args)
    return 2


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(pose_argv(argv))
    if args.command == "watch" and args.count is not None and args.count < 1:
        parser.error("--count must be at least 1")
    if args.config is not None and not args.config.is_file():
        parser.error(f"--config {args.config}: no such file")
    try:
        return run(args)
    except TelemetryError as exc:  # includes NoReplyError and bad configs/endpoints
        return _fail(str(exc))
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
