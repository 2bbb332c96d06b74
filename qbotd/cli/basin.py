"""``qbotd basin``: sweep start poses, write the map (PREFIX.png) and the start region (PREFIX.npz).

Every start of the grid runs the whole trajectory against the in-process plant, the
starts stepped together as arrays (qbotd.basin.batch) in ``--jobs`` worker processes
(qbotd.basin.sweep), with the same period, law, limits and settle test as ``qbotd
simulate``. The region file is what ``[start_gate] kind = "region"`` loads.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from typing import Any

from drivers import cliargs
from qbotd.config import Config, ConfigError, load_config
from qbotd.control import table_load as tableload
from qbotd.sim.inprocess import MAX_DT_S, MIN_DT_S
from qbotd.sim.plant_flags import PLANT_FLAGS, plant_from_args

__all__ = ["add_parser", "angle", "cmd_basin", "span"]

SUPPORTED_PLANT_KEYS = (
    "forward_speed_scale", "omega_scale", "actuation_latency_s", "start_delay_s",
)  # fmt: skip
EPILOG = """\
example (the issue's acceptance sweep, +-1 m and every heading at 0.1 m / pi/8):
  qbotd basin --table builtin:circle_r0.5_T9 --x-range=-1,1 --y-range=-1,1 \\
      --theta-range=-pi,pi --step 0.1 --theta-step pi/8 --jobs 2 --out circle_r05
  # then in the daemon's config:  [start_gate] kind = "region"  region = "circle_r05.npz"
"""
_ANGLE = re.compile(r"^\s*([+-]?)\s*(\d*\.?\d*)\s*\*?\s*pi\s*(?:/\s*(\d+\.?\d*))?\s*$")


def angle(text: str) -> float:
    """A number, or a multiple of pi: ``pi``, ``-pi``, ``pi/8``, ``2pi``, ``-0.5*pi/2``."""
    m = _ANGLE.match(text)
    if m is None:
        return cliargs.finite(text)
    sign, factor, divisor = m.groups()
    value = (float(factor) if factor else 1.0) * math.pi / (float(divisor) if divisor else 1.0)
    return -value if sign == "-" else value


def span(text: str) -> tuple[float, float]:
    """``A,B`` (numbers or multiples of pi) with A <= B."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected A,B, got {text!r}")
    try:
        low, high = angle(parts[0]), angle(parts[1])
    except (argparse.ArgumentTypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected A,B as numbers, got {text!r}") from None
    if not low <= high:
        raise argparse.ArgumentTypeError(f"expected A <= B, got {text!r}")
    return low, high


def _positive_angle(text: str) -> float:
    try:
        value = angle(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive angle, got {text!r}") from None
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _progress(done: int, total: int, elapsed_s: float) -> None:
    print(
        f"basin: {done}/{total} starts ({100 * done / total:.0f} %), {elapsed_s:.1f} s",
        file=sys.stderr,
        flush=True,
    )


def cmd_basin(args: argparse.Namespace) -> int:
    """Sweep, write PREFIX.png and PREFIX.npz, print the figures."""
    from qbotd.basin.report import basin_report

    folder = Path(args.out).expanduser().parent
    if not folder.is_dir():
        raise ConfigError(f"--out: no directory {folder} to write {Path(args.out).name}.png in")
    config = load_config(args.config) if args.config else Config()
    config = config.replace(plant=plant_from_args(config.plant, args))
    table = tableload.open_gains(args.table, config, ".")
    report = basin_report(
        table,
        config,
        table_name=args.table,
        ranges=(args.x_range, args.y_range, args.theta_range),
        steps=(args.step, args.theta_step),
        dt_s=args.dt,
        jobs=args.jobs,
        prefix=args.out,
        progress=None if args.quiet else _progress,
    )
    if args.json:
        print(json.dumps(report))
    else:
        _print(report)
    return 0


def _print(report: dict[str, Any]) -> None:
    c = report["criterion"]
    print(
        f"{report['starts']} starts in {report['elapsed_s']:.1f} s ({report['jobs']} jobs): "
        f"{report['converged']} converge, {report['admitted']} admitted (settle <= "
        f"{c['max_settle_s']:g} s, reversing <= {100 * c['max_reversing_fraction']:g} %, "
        f"at the wheel limit <= {100 * c['max_saturated_fraction']:g} %)"
    )
    e = report["ellipse"]
    print(
        f"today's ellipse admits {e['admitted']} of them; {e['reversing']} of those reverse "
        f"and {e['saturated']} saturate beyond the criterion, {e['refused_by_region']} are "
        "refused by the region"
    )
    print(f"wrote {report['png']} and {report['region']}")


def add_parser(sub: Any) -> None:
    """Add ``basin`` to the subcommands ``sub``."""
    parser = sub.add_parser(
        "basin",
        help="sweep start poses: the map (PNG) and the start region the gate can load",
        description="Run every start pose of a grid (x, y, heading) through the whole "
        "trajectory against the in-process plant (the law, limits, period and settle test "
        "of `qbotd simulate`, no start gate), all starts stepped together as arrays in "
        "--jobs processes, progress on stderr. For each start: converged, settle time, the "
        "fraction of ticks reversing (v < 0) and at the wheel limit. Writes PREFIX.png (one "
        "panel per heading, the admitted region outlined) and PREFIX.npz, the start region "
        "`[start_gate] kind = \"region\"` loads; the criterion is [start_gate]'s of --config. "
        "Ranges with a negative end need the '=' form (--x-range=-1,1); angles may be "
        "written with pi (pi/8, -pi).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--table", required=True, help="gain table path or builtin:NAME")
    parser.add_argument(
        "--config",
        type=Path,
        help="config for the corrections, limits, [plant], [run], [safety] geofence and the "
        "[start_gate] criterion (default: the defaults)",
    )
    for name, default, what in (("x", "-1,1", "m"), ("y", "-1,1", "m"), ("theta", "-pi,pi", "rad")):
        parser.add_argument(
            f"--{name}-range",
            type=span,
            default=span(default),
            metavar="A,B",
            help=f"start {name} from A to B, {what} (default {default}; a whole turn of "
            "headings leaves B out)" if name == "theta" else f"start {name} from A to B, "
            f"{what} (default {default})",
        )
    parser.add_argument(
        "--step", type=cliargs.positive, default=0.1, metavar="M", help="x and y step, m (0.1)"
    )
    parser.add_argument(
        "--theta-step",
        type=_positive_angle,
        default=math.pi / 8,
        metavar="RAD",
        help="heading step, rad (default pi/8)",
    )
    parser.add_argument(
        "--dt",
        type=cliargs.bounded(MIN_DT_S, MAX_DT_S, "s"),
        default=0.01,
        help="control period, s (default 0.01, as qbotd simulate)",
    )
    group = parser.add_argument_group(
        "plant imperfections (SI units; each defaults to its [plant] key of --config; pose "
        "noise and lost frames are not modelled: a sweep is deterministic)"
    )
    for f in PLANT_FLAGS:
        if f.key in SUPPORTED_PLANT_KEYS:
            group.add_argument(
                f.flag, type=f.kind, metavar=f.metavar, help=f"{f.help} (plant.{f.key})"
            )
    parser.add_argument(
        "--jobs", type=int, default=None, metavar="N", help="worker processes (default: cores)"
    )
    parser.add_argument(
        "--out", required=True, metavar="PREFIX", help="write PREFIX.png and PREFIX.npz"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    parser.set_defaults(func=cmd_basin)
