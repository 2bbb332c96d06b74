"""``python -m gains``: build gain tables, check controllability, fit and compare networks.

Every argument is validated before any work; a bad one is reported in one line and the
command exits with status 2 having written nothing.
"""

from __future__ import annotations

import argparse
import json
import logging
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from gains import bench, cli_nn
from gains.argtypes import finite, float_list, non_negative, positive
from gains.build import build_table
from gains.controllability import controllability_gramian
from gains.errors import GainsError
from gains.progress import PROGRESS_EVERY_S, IntegrationProgress
from gains.reference import Reference, WheelLimits
from gains.tablefile import save_table
from gains.trajectories import Circle, FigureEight, Line, load_waypoints
from gains.weights import Weights, load_weights

__all__ = ["main"]

logger = logging.getLogger(__name__)


def add_reference_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags that choose and shape a reference trajectory."""
    g = parser.add_argument_group("reference trajectory")
    g.add_argument(
        "--trajectory",
        required=True,
        choices=["circle", "figure8", "line", "waypoints"],
        help="path shape: the thesis's circle, a figure-eight, a straight line, or waypoints",
    )
    g.add_argument("--radius", type=positive, help="circle radius, m")
    g.add_argument("--period", type=positive, help="circle / figure-eight period, s")
    g.add_argument("--half-width", type=positive, help="figure-eight half width, m")
    g.add_argument("--speed", type=finite, help="line speed, m/s")
    g.add_argument("--heading", type=finite, default=0.0, help="line heading, rad (default 0)")
    g.add_argument("--x0", type=finite, default=0.0, help="line start x, m (default 0)")
    g.add_argument("--y0", type=finite, default=0.0, help="line start y, m (default 0)")
    g.add_argument("--waypoints", type=Path, help="CSV of t_s,x_m,y_m rows (first at t = 0)")


def reference_from(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Reference:
    """Build the reference the flags describe, or exit 2 naming the missing flag."""

    def need(*names: str) -> None:
        for name in names:
            if getattr(args, name.replace("-", "_")) is None:
                parser.error(f"--trajectory {args.trajectory} needs --{name}")

    match args.trajectory:
        case "circle":
            need("radius", "period")
            return Circle(args.radius, args.period)
        case "figure8":
            need("half-width", "period")
            return FigureEight(args.half_width, args.period)
        case "line":
            need("speed")
            return Line(args.speed, heading_rad=args.heading, x0_m=args.x0, y0_m=args.y0)
        case _:
            need("waypoints")
            return load_waypoints(args.waypoints)


def _weights_from(args: argparse.Namespace) -> Weights:
    if args.weights is not None:
        if args.q or args.r or args.f:
            raise GainsError("give either --weights FILE or --q/--r/--f, not both")
        return load_weights(args.weights)
    return Weights.from_diagonals(args.q or (1, 1, 1), args.r or (1, 1), args.f or (1, 1, 1))


def cmd_build(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Build a table and write it; print its summary."""
    if args.dt > args.duration:
        parser.error(f"--dt {args.dt} is larger than --duration {args.duration}")
    reference = reference_from(args, parser)
    table = build_table(
        reference,
        _weights_from(args),
        duration_s=args.duration,
        dt_s=args.dt,
        limits=WheelLimits(max_wheel_speed_mps=args.max_wheel_speed),
        command=shlex.join(["python", "-m", "gains", *args.argv]),
        progress=None
        if args.quiet
        else IntegrationProgress(args.duration, every_s=args.progress_every, stream=sys.stderr),
    )
    save_table(table, args.out)
    summary = {"out": str(args.out), **table.summary()}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {args.out}")
        ref = summary["reference"]
        print(f"  reference   {', '.join(f'{k}={v}' for k, v in ref.items())}")
        print(
            f"  horizon     {table.duration:g} s, dt {table.dt_s:g} s, {len(table.times)} samples"
        )
        print(f"  K(0)        {summary['gain_at_0']}")
        print(f"  K range     min {summary['gain_min']}")
        print(f"              max {summary['gain_max']}")
        solver = table.meta["solver"]
        print(f"  solver      {solver['method']} rtol {solver['rtol']:g} atol {solver['atol']:g}")
    return 0


def cmd_check(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Controllability Gramian over [t0, tf]: rank and smallest singular value."""
    if args.tf <= args.t0:
        parser.error(f"--tf {args.tf} must be greater than --t0 {args.t0}")
    report = controllability_gramian(reference_from(args, parser), args.t0, args.tf)
    result = {
        "t0_s": args.t0,
        "tf_s": args.tf,
        "rank": report.rank,
        "smallest_singular_value": report.smallest_singular_value,
        "singular_values": report.singular_values.tolist(),
        "controllable": report.controllable,
    }
    if args.json:
        print(json.dumps(result))
    else:
        verdict = "controllable" if report.controllable else "NOT controllable"
        print(f"Gramian over [{args.t0:g}, {args.tf:g}] s: rank {report.rank} of 3 ({verdict})")
        print(f"  singular values {[float(f'{s:.6g}') for s in report.singular_values]}")
        print(f"  smallest        {report.smallest_singular_value:.6g}")
    return 0 if report.controllable else 1


def make_parser() -> argparse.ArgumentParser:
    """The full command line, with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="python -m gains",
        description="Offline LQR gain toolchain for qbotd (time-varying LQR along a reference).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    build = sub.add_parser(
        "build",
        help="integrate the Riccati equation and write a gain table",
        description="Build a gain table: check the reference is drivable, integrate the "
        "Riccati ODE backwards from P(T) = F, write a self-describing .npz (gains/README.md). "
        "A long build shows its progress on stderr.",
    )
    add_reference_arguments(build)
    build.add_argument("--duration", type=positive, required=True, help="horizon, s")
    build.add_argument("--dt", type=positive, required=True, help="table grid step, s")
    w = build.add_argument_group("LQR weights (default: identities, as in the thesis)")
    w.add_argument("--q", type=float_list(3), help="diagonal of Q, e.g. 1,1,1")
    w.add_argument("--r", type=float_list(2), help="diagonal of R, e.g. 1,1")
    w.add_argument("--f", type=float_list(3), help="diagonal of F (terminal), e.g. 1,1,1")
    w.add_argument("--weights", type=Path, help="TOML file with full Q, R, F matrices")
    build.add_argument(
        "--max-wheel-speed", type=positive, default=0.7, help="wheel limit, m/s (default 0.7)"
    )
    build.add_argument("--out", type=Path, required=True, help="table file to write (.npz)")
    build.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    build.add_argument(
        "--quiet",
        action="store_true",
        help="no progress on stderr (else a line every --progress-every seconds of a build)",
    )
    build.add_argument(
        "--progress-every",
        type=positive,
        default=PROGRESS_EVERY_S,
        metavar="S",
        help=f"seconds of wall time between progress lines (default {PROGRESS_EVERY_S:g})",
    )
    build.set_defaults(func=cmd_build, parser=build)

    check = sub.add_parser(
        "check",
        help="controllability Gramian of the linearised error dynamics",
        description="Integrate the controllability Gramian along the reference over [t0, tf] "
        "and print its rank and smallest singular value. Exit 0 if controllable, 1 if not. "
        "The reference is not checked for drivability here, so degenerate ones can be examined.",
    )
    add_reference_arguments(check)
    check.add_argument("--t0", type=non_negative, default=0.0, help="start, s (default 0)")
    check.add_argument("--tf", type=positive, required=True, help="end, s")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    check.set_defaults(func=cmd_check, parser=check)

    cli_nn.register(sub)
    bench.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = make_parser()
    args = parser.parse_args(argv)
    args.argv = argv
    try:
        if args.command in ("build", "check"):
            status: int = args.func(args, args.parser)
        else:
            status = args.func(args)
    except GainsError as exc:
        getattr(args, "parser", parser).error(str(exc))
    return status
