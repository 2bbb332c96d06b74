"""``python -m qbotd.telemetry.cli_demo``: serve the toy robot of ``demo`` on zenoh.

A stand-in daemon for trying qbotctl: poses are the nominal circle plus a decaying error.
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from pathlib import Path

from qbotd.runtime.records import Event
from qbotd.telemetry.config import DEFAULT_ENDPOINT, ZenohSettings
from qbotd.telemetry.demo import ToyRobot, make_tick
from qbotd.telemetry.publisher import Telemetry

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Serve the toy robot until --seconds have passed or Ctrl-C."""
    parser = argparse.ArgumentParser(
        prog="python -m qbotd.telemetry.cli_demo",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--listen", default=DEFAULT_ENDPOINT, help="zenoh listen endpoint")
    parser.add_argument("--config", type=Path, help="zenoh json5 config file (auth, ACL)")
    parser.add_argument("--id", default="qbot", help="robot id (default qbot)")
    parser.add_argument("--rate", type=float, default=100.0, help="tick rate in Hz (default 100)")
    parser.add_argument("--seconds", type=float, default=math.inf, help="stop after S seconds")
    args = parser.parse_args(argv)
    if not 0 < args.rate <= 2000:
        parser.error("--rate must be in (0, 2000] Hz")
    logging.basicConfig(level=logging.INFO)
    robot = ToyRobot()
    settings = ZenohSettings(listen=(args.listen,), config_path=args.config)
    with Telemetry(
        settings=settings, robot_id=args.id, status_provider=robot.status, command_handler=robot
    ) as telemetry:
        print(f"READY {args.listen} robot {args.id}", flush=True)
        telemetry.publish_event(Event(kind="mode", stamp_s=time.monotonic(), detail="idle"))
        period_s, seq, t0 = 1.0 / args.rate, 0, time.monotonic()
        try:
            while time.monotonic() - t0 < args.seconds:
                telemetry.publish_tick(make_tick(seq, dt_s=period_s, mode=robot.mode))
                seq += 1
                time.sleep(max(0.0, t0 + seq * period_s - time.monotonic()))
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
