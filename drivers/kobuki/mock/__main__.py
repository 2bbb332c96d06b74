"""python -m drivers.kobuki.mock: a simulated Kobuki base on a pseudo-terminal."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from pathlib import Path

from drivers import cliargs
from drivers.hal import Pose2D
from drivers.kobuki.firmware import KobukiFirmware
from drivers.kobuki.mock.control import COMMAND_HELP, ControlError, apply_line
from drivers.plant import DiffDrivePlant, PlantParams
from drivers.threads import NamedThread

logger = logging.getLogger("drivers.kobuki.mock")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m drivers.kobuki.mock",
        description=(
            "Simulated Kobuki firmware: creates a pseudo-terminal, links PATH to it, prints "
            "'READY <pty device>' on stdout, streams 50 Hz feedback from its own plant model "
            "and executes base-control commands as the firmware does. Stops on SIGTERM/SIGINT "
            "and removes the link."
        ),
        epilog=COMMAND_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--link",
        required=True,
        type=Path,
        help="symlink to create, pointing at the pty (like /dev/kobuki)",
    )
    parser.add_argument(
        "--latency",
        type=cliargs.non_negative,
        default=0.0,
        help="command dead time in s (the real base: about 0.2; default 0)",
    )
    parser.add_argument(
        "--watchdog",
        type=cliargs.positive,
        default=None,
        help="firmware watchdog in s: stop without base control (default off)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed for noise and faults")
    parser.add_argument(
        "--wheel-base",
        type=cliargs.positive,
        default=0.235,
        help="plant wheel base in m (QBot 2: 0.235)",
    )
    parser.add_argument(
        "--speed-scale",
        type=cliargs.positive,
        default=1.0,
        help="plant forward-speed scale (calibration error; default 1)",
    )
    parser.add_argument(
        "--pose",
        type=cliargs.pose,
        default=Pose2D(0.0, 0.0, 0.0),
        help="start pose X,Y,THETA in m, m, rad",
    )
    parser.add_argument("--battery", type=cliargs.non_negative, default=16.1, help="battery V")
    parser.add_argument("--no-stdin", action="store_true", help="do not read control lines")
    parser.add_argument("-v", "--verbose", action="store_true", help="log at debug level")
    return parser


def _read_control(fw: KobukiFirmware, done: threading.Event) -> None:
    for line in sys.stdin:
        if done.is_set():
            return
        try:
            reply = apply_line(fw, line)
        except ControlError as exc:
            print(f"ERROR {exc}", file=sys.stderr, flush=True)
            continue
        if reply is not None:
            print(reply, flush=True)
        elif line.strip():
            print(f"OK {line.strip()}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(cliargs.pose_argv(argv, ("--pose",)))
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
    )
    if not args.link.parent.is_dir():
        print(f"error: directory of --link does not exist: {args.link.parent}", file=sys.stderr)
        return 2
    plant = DiffDrivePlant(
        PlantParams(wheel_base_m=args.wheel_base, forward_speed_scale=args.speed_scale),
        pose=args.pose,
    )
    fw = KobukiFirmware(
        plant,
        link_path=args.link,
        command_latency_s=args.latency,
        firmware_watchdog_s=args.watchdog,
        seed=args.seed,
        battery_v=args.battery,
    )
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    try:
        device = fw.start()
    except OSError as exc:
        print(f"error: cannot serve on {args.link}: {exc}", file=sys.stderr)
        return 2
    try:
        print(f"READY {device}", flush=True)
        if not args.no_stdin:
            NamedThread(
                target=_read_control, args=(fw, done), name="kobuki-mock-ctl", daemon=True
            ).start()
        while not done.wait(0.5):
            pass
    finally:
        fw.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
