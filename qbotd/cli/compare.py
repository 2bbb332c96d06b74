"""``qbotd compare RECORDING [--config FILE] [--out FILE.rrd] [--json]``: a recorded run beside
its simulation (qbotd.analysis.compare), printed side by side and written as a Rerun recording.

Exit status: 0 compared, 2 a recording, config or table that cannot be used, or an output
that cannot be written.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_parser", "cmd_compare", "side_by_side"]

EPILOG = """\
example:
  qbotd sim --speed-scale 1.2 --record run.rrd     # a robot driving 1.2x the command
  qbotd compare run.rrd                            # the ideal model: the difference shows
  qbotd calibrate run.rrd --out cal.toml
  qbotd compare run.rrd --config cal.toml --out cmp.rrd   # the calibrated robot: it closes
  rerun cmp.rrd
"""

_ROWS = (
    ("settle_time_s", "s"), ("rms_position_error_m", "m"), ("max_position_error_m", "m"),
    ("path_length_m", "m"), ("final_position_error_m", "m"), ("final_heading_error_rad", "rad"),
    ("duration_s", "s"),
)  # fmt: skip


def side_by_side(summaries: dict[str, dict[str, Any]]) -> str:
    """The two summaries as rows: metric, experiment, simulation, simulation - experiment."""
    def value(d: dict[str, Any], key: str) -> float | None:
        if key == "final_position_error_m":
            return math.hypot(*d["final_error"][:2])
        if key == "final_heading_error_rad":
            return float(d["final_error"][2])
        v = d.get(key)
        return None if v is None else float(v)

    lines = [f"{'':<26}{'experiment':>12}{'simulation':>12}{'difference':>12}"]
    for key, unit in _ROWS:
        e, s = value(summaries["experiment"], key), value(summaries["simulation"], key)
        diff = None if e is None or s is None else s - e
        cells = "".join(f"{'-' if v is None else f'{v:.4f}':>12}" for v in (e, s, diff))
        lines.append(f"{key + ' (' + unit + ')':<26}{cells}")
    return "\n".join(lines)


def cmd_compare(args: argparse.Namespace) -> int:
    """Re-simulate, print, write the Rerun recording."""
    from gains import GainsError
    from qbotd.analysis.compare import compare_recording
    from qbotd.analysis.compare_rrd import write_comparison
    from qbotd.config import ConfigError, load_config
    from qbotd.recording.reader import ReadError

    out = args.out or args.recording.with_name(f"{args.recording.stem}-compare.rrd")
    if out.suffix != ".rrd":
        print(f"qbotd compare: {out}: the comparison is a Rerun recording, name it .rrd",
              file=sys.stderr)  # fmt: skip
        return 2
    try:
        given = load_config(args.config) if args.config else None
        print(f"qbotd compare: reading {args.recording} and simulating its run ...",
              file=sys.stderr)  # fmt: skip
        cmp = compare_recording(args.recording, given=given, table_spec=args.table)
        write_comparison(cmp, out)
    except (ReadError, ConfigError, GainsError) as exc:
        message = str(exc)
        prefix = "" if message.startswith(str(args.recording)) else f"{args.recording}: "
        print(f"qbotd compare: {prefix}{message}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"qbotd compare: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    summaries = cmp.summaries()
    if args.json:
        print(json.dumps(summaries))
    else:
        print(f"{args.recording}: table {cmp.table_name}, start "
              f"({cmp.start.x_m:.3f}, {cmp.start.y_m:.3f}, {cmp.start.theta_rad:.3f})")
        print(f"simulated robot: {cmp.model.robot}; pose latency {cmp.pose_latency_s:.4f} s "
              f"(the run's median pose age)\n")  # fmt: skip
        print(side_by_side(summaries))
        distance = float(np.hypot(cmp.difference[:, 0], cmp.difference[:, 1]).max())
        print(f"\nsimulated - measured position: at most {distance:.4f} m apart")
    print(f"comparison written to {out}; open it with: rerun {out}", file=sys.stderr)
    return 0


def add_parser(sub: Any) -> None:
    """Register ``qbotd compare`` on the CLI's subparsers."""
    parser = sub.add_parser(
        "compare",
        help="a recorded run beside its simulation",
        description="Re-simulate a recorded run (its table, the start pose it measured, the "
        "corrections and controller settings it used) on the in-process plant, print the "
        "experiment's and the simulation's settle time, RMS and max error, path length and "
        "final error side by side, and write a Rerun recording with both paths, their "
        "difference over time and a ready layout. Without --config the simulated robot is "
        "the ideal one (the model); --config FILE simulates the robot that file describes: "
        "a calibration (qbotd calibrate --out) or a robot's config, its corrections read as "
        "the robot's measured scales (1 / correction) and its [control] actuation_latency_s "
        "as the robot's latency.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("recording", type=Path, help="a .rrd recording written by qbotd")
    parser.add_argument("--config", type=Path, metavar="FILE",
                        help="the robot to simulate (a calibration or a config)")  # fmt: skip
    parser.add_argument("--out", type=Path, metavar="FILE.rrd",
                        help="the comparison (default: RECORDING-compare.rrd)")  # fmt: skip
    parser.add_argument("--table", metavar="SPEC",
                        help="the run's table, for recordings that do not name it")  # fmt: skip
    parser.add_argument("--json", action="store_true",
                        help='print {"experiment": summary, "simulation": summary}')  # fmt: skip
    parser.set_defaults(func=cmd_compare)
