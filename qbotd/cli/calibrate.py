"""``qbotd calibrate RECORDING [--out FILE.toml] [--json]``: the robot's speed scales and
latencies from one recorded run, and the config fragment that corrects them.

Exit status: 0 done, 2 a recording that cannot be calibrated (missing, cut short, not a
qbotd recording, too short or not moving enough) or an output that cannot be written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from drivers import cliargs
from qbotd.cli.helpfmt import ExampleHelpFormatter

__all__ = ["add_parser", "cmd_calibrate"]


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit the recording, print the estimates, write the fragment."""
    from qbotd.calibration import (
        CalibrationError,
        FitLimits,
        calibrate_run,
        fragment,
        read_recording,
        table,
    )

    limits = FitLimits(max_latency_s=args.max_latency, window_s=args.max_latency + 0.1)
    try:
        cal = calibrate_run(read_recording(args.recording), limits)
        text = fragment(cal, args.recording.name, args.table)
    except CalibrationError as exc:
        message = str(exc)
        prefix = "" if message.startswith(str(args.recording)) else f"{args.recording}: "
        print(f"qbotd calibrate: {prefix}{message}", file=sys.stderr)
        return 2
    if args.out is not None:
        try:
            args.out.write_text(text)
        except OSError as exc:
            print(f"qbotd calibrate: cannot write {args.out}: {exc.strerror}", file=sys.stderr)
            return 2
    if args.json:
        print(json.dumps({**cal.to_dict(), "config": str(args.out) if args.out else None}))
    else:
        print(table(cal, str(args.recording)))
        print(
            f"\nconfig fragment written to {args.out}" if args.out else f"\n{text}",
            end="\n" if args.out else "",
        )
    return 0


def add_parser(sub: Any) -> None:
    """Register ``qbotd calibrate`` on the CLI's subparsers."""
    parser = sub.add_parser(
        "calibrate",
        help="the robot's speed scales and latencies from a recorded run",
        description="Fit, by least squares over a recorded run's commands and measured poses, "
        "the robot's forward-speed scale and turn-rate scale (driven over commanded), its "
        "actuation latency and its pose latency, each with a one-sigma uncertainty; print "
        "them and the config fragment that corrects them ([run] v_correction = "
        "1/speed_scale, omega_correction = 1/omega_scale, [control] actuation_latency_s), "
        "which every --config accepts. See deploy/CALIBRATION.md.",
        epilog="example: a simulated robot that drives 20 % faster than commanded, then the\n"
        "run corrected with the fragment:\n"
        "  qbotd sim --speed-scale 1.2 --record run.rrd\n"
        "  qbotd calibrate run.rrd --out robot.toml\n"
        "  qbotd sim --speed-scale 1.2 --config robot.toml",
        formatter_class=ExampleHelpFormatter,
    )
    parser.add_argument("recording", type=Path, help="a .rrd recording written by qbotd")
    parser.add_argument("--out", type=Path, help="write the TOML fragment here")
    parser.add_argument(
        "--table",
        metavar="NAME",
        help="write the corrections as a [[corrections]] entry for this table (the one the "
        "run used: a spec or its name, e.g. circle_r0.5_T9) instead of [run]",
    )
    parser.add_argument(
        "--max-latency",
        type=cliargs.bounded(0.05, 0.9, "s"),
        default=0.5,
        metavar="S",
        help="search the actuation latency up to this, s (default 0.5; the windows are "
        "0.1 s longer)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print the estimates as one JSON object"
    )
    parser.set_defaults(func=cmd_calibrate)
