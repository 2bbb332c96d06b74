"""python -m drivers.kobuki.probe: print a Kobuki's feedback as JSON lines; optionally drive it."""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import queue
import signal
import sys
import time

from drivers.errors import DriverError
from drivers.hal import DriveCommand
from drivers.kobuki.driver import KobukiBase
from drivers.kobuki.state import KobukiFeedback


def _drive(text: str) -> DriveCommand:
    parts = text.split(",")
    try:
        v, omega = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError("expected V,OMEGA (m/s, rad/s), e.g. 0.1,0.5") from None
    if not (math.isfinite(v) and math.isfinite(omega)) or abs(v) > 0.7 or abs(omega) > 2 * math.pi:
        raise argparse.ArgumentTypeError("V must be within +-0.7 m/s and OMEGA within +-2 pi rad/s")
    return DriveCommand(v, omega)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text}") from None
    if not (math.isfinite(value) and 0.0 < value <= 3600.0):
        raise argparse.ArgumentTypeError("seconds must be in (0, 3600]")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m drivers.kobuki.probe",
        description=(
            "Open a Kobuki (a device, a pty from the mock, or any pyserial URL) and print one "
            "JSON object per feedback packet on stdout. With --drive it commands (V, OMEGA) "
            "for --seconds, converted to (speed, radius) exactly as the official driver does, "
            "then commands a stop and exits 0. Exit 1 if no feedback arrives."
        ),
    )
    parser.add_argument("--port", required=True, help="device path or pyserial URL (/dev/kobuki)")
    parser.add_argument("--drive", type=_drive, default=None, metavar="V,OMEGA",
                        help="body velocity to command, m/s and rad/s (negative: --drive=-0.1,0)")
    parser.add_argument("--seconds", type=_seconds, default=2.0,
                        help="how long to print (and drive), default 2")
    parser.add_argument("--connect-timeout", type=_seconds, default=3.0,
                        help="give up if no feedback within this many seconds, default 3")
    return parser


def feedback_json(fb: KobukiFeedback) -> str:
    basic = {f.name: getattr(fb.basic, f.name) for f in dataclasses.fields(fb.basic)}
    del basic["battery_dv"]  # printed in volts
    return json.dumps({
        "received_s": round(fb.received_s, 6),
        **basic,
        "battery_v": fb.battery_v,
        "heading_rad": fb.heading_rad,
        "angle_rate_radps": fb.angle_rate_radps,
        "cliff_adc": fb.cliff_adc,
        "current_a": fb.current_a,
    })


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(name)s %(levelname)s %(message)s")
    stopping = False
    packets: queue.SimpleQueue[KobukiFeedback] = queue.SimpleQueue()

    def on_signal(*_: object) -> None:
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        base = KobukiBase.from_url(args.port, on_feedback=packets.put)
    except (DriverError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    with base:
        if not base.wait_online(args.connect_timeout):
            print(f"error: no feedback from {args.port} within {args.connect_timeout} s "
                  f"({base.health().last_error or 'port open, stream silent'})", file=sys.stderr)
            return 1
        end = time.monotonic() + args.seconds
        while not stopping and time.monotonic() < end:
            if args.drive is not None:
                base.command(args.drive)  # refreshed well within the watchdog
            try:
                fb = packets.get(timeout=0.01)
            except queue.Empty:
                continue
            try:
                print(feedback_json(fb), flush=True)
            except BrokenPipeError:
                # The reader has gone (``| head -3``): stop the base and end quietly, as a
                # Unix tool does; stdout goes to /dev/null so the exit flush cannot raise.
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                break
        base.stop()
        time.sleep(0.05)
        health = base.health()
        print(f"probe: {health.packets_ok} packets, {health.packets_dropped} dropped, firmware "
              f"{health.firmware_version}, udid {health.udid}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
