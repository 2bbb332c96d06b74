"""``qbotd``: run the service, the simulated main job, batch simulations, and stop the base.

    qbotd run --config PATH         the service (what systemd starts)
    qbotd sim [...]                 the thesis's default case against the world simulator
    qbotd simulate --table --x0     the controller against the in-process plant, fast
    qbotd stop-base --config PATH   command the base to stop (systemd's ExecStopPost)

Exit status: 0 success, 1 a run or start-up failed, 2 bad arguments or configuration.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from drivers import cliargs
from gains import GainsError
from qbotd import benchreport, cli_calibrate
from qbotd.config import Config, ConfigError, load_config
from qbotd.factory import StartupError
from qbotd.simulate import MAX_DT_S, MIN_DT_S
from qbotd.tables import builtin_names, open_table
from qbotd.telemetry.endpoints import listen_endpoint

__all__ = ["main"]

logger = logging.getLogger("qbotd")

DEFAULT_TABLE = "builtin:circle_r0.5_T9"


def _print_summary(result: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
        return

    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, list):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return "none" if v is None else str(v)

    width = max(len(k) for k in result)
    for key, value in result.items():
        print(f"{key:<{width}}  {fmt(value)}")


def cmd_simulate(args: argparse.Namespace) -> int:
    """Batch simulation against the in-process plant."""
    from qbotd.simulate import simulate

    table = open_table(args.table)
    config = load_config(args.config) if args.config else Config()
    if args.v_correction is not None:
        config = config.replace(run__v_correction=args.v_correction)
    result = simulate(table, args.x0, dt_s=args.dt, config=config, check_gate=not args.no_gate)
    if result.refused is not None:
        print(f"qbotd simulate: start refused: {result.refused}", file=sys.stderr)
        return 1
    summary = result.summary.to_dict() if result.summary else {}
    summary.pop("samples", None)
    _print_summary({**summary, "mode": result.mode, "reason": result.reason}, args.json)
    return 0 if result.mode == "finished" else 1


def cmd_sim(args: argparse.Namespace) -> int:
    """The main job: daemon + world simulator over a pty and loopback UDP."""
    from qbotd.service import Service
    from qbotd.simjob import sim_config, world_arguments, world_process

    table = open_table(args.table)
    base = load_config(args.config) if args.config else Config()
    world_args = world_arguments(
        base.plant,
        x0=args.x0,
        speed_scale=args.speed_scale,
        start_delay_s=args.start_delay,
        pose_noise_m=args.pose_noise,
    )
    world_args += ["--bump-period", str(args.bump_period), "--version", args.natnet_version]
    world_args += ["--kobuki-latency", str(args.kobuki_latency)]
    with world_process(world_args) as world:
        config = sim_config(
            world,
            base=base,
            zenoh_listen=args.zenoh_listen,
            telemetry=not args.no_telemetry,
            record=not args.no_record,
            duration_s=args.duration or 0.0,
        )
        if args.v_correction is not None:
            config = config.replace(run__v_correction=args.v_correction)
        if args.rate is not None:
            config = config.replace(daemon__rate_hz=args.rate)
        service = Service(
            config, table, table_name=args.table, record_path=args.record, exit_after_run=True
        )
        result = service.run()
    if result.refusal is not None:
        print(f"qbotd sim: start {result.refusal}", file=sys.stderr)
        return 1
    summary = result.summary.to_dict() if result.summary else {"settle_time_s": None}
    summary.pop("samples", None)
    loop = result.loop
    out = {
        **summary,
        "mode": result.mode,
        "reason": result.reason,
        "loop_rate_hz": loop.rate_hz_measured,
        "lateness_p50_s": summary.get("lateness_p50_s"),  # the run's, as in its recording
        "lateness_p99_s": summary.get("lateness_p99_s"),
        "compute_p99_s": loop.compute_p99_s,
        "overruns": loop.overruns,
        "faults": result.faults,
        "recording": result.recordings[0] if result.recordings else None,
        "recording_error": result.recording_errors[0] if result.recording_errors else None,
    }
    _print_summary(out, args.json)
    if result.recordings and not args.json:
        print(
            f"\nrecording written to {result.recordings[0]}\n"
            f"open it with: rerun {result.recordings[0]}"
        )
    return 0 if result.mode == "finished" else 1


def cmd_run(args: argparse.Namespace) -> int:
    """The service, until SIGTERM or SIGINT."""
    from qbotd.service import Service

    config = load_config(args.config)
    table = open_table(config.run.table, config.base_dir)
    result = Service(config, table, table_name=config.run.table).run()
    logger.info("stopped in mode %s (%s)", result.mode, result.reason)
    return 0


def cmd_stop_base(args: argparse.Namespace) -> int:
    """Send stop packets straight to the base, without the daemon."""
    from qbotd.stopbase import stop_base

    config = load_config(args.config)
    return stop_base(config)


def make_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(
        prog="qbotd",
        description="Time-varying LQR trajectory tracking for the Quanser QBot 2 (Kobuki base) "
        "with OptiTrack pose.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser(
        "run", help="run the service (what systemd starts)", description=cmd_run.__doc__
    )
    run.add_argument(
        "--config", type=Path, required=True, help="TOML config (see deploy/qbotd.toml)"
    )
    run.set_defaults(func=cmd_run)

    sim = sub.add_parser(
        "sim",
        help="the thesis's default case against the world simulator (the main job)",
        description="Start the world simulator (simulated Kobuki firmware on a pty, simulated "
        "Motive server on loopback UDP), run the daemon against it through the real drivers on "
        "r = 0.5 m, T = 9 s, 3 laps from (0.4, 0, pi/2), and print the run summary. The "
        "--config's [plant] section shapes the simulated robot where no flag says otherwise.",
    )
    sim.add_argument(
        "--table",
        default=DEFAULT_TABLE,
        help=f"gain table (default {DEFAULT_TABLE}; builtins: {', '.join(builtin_names())})",
    )
    sim.add_argument(
        "--x0",
        type=cliargs.pose,
        help="start pose X,Y,THETA (default: the config's plant.start_pose, else 0.4,0,pi/2)",
    )
    sim.add_argument(
        "--duration",
        type=cliargs.positive,
        help="stop after this much trajectory time, s (default: the whole table)",
    )
    sim.add_argument(
        "--record", type=Path, help="recording file (default: runs/qbotd-<id>-<time>.rrd)"
    )
    sim.add_argument("--no-record", action="store_true", help="do not write a recording")
    sim.add_argument(
        "--zenoh-listen",
        type=listen_endpoint,
        help="zenoh endpoint to listen on (default tcp/127.0.0.1:7447)",
    )
    sim.add_argument("--no-telemetry", action="store_true", help="no zenoh session")
    sim.add_argument(
        "--config", type=Path, help="base config to start from (drivers are overridden)"
    )
    sim.add_argument("--rate", type=cliargs.positive, help="loop rate, Hz (default 100)")
    sim.add_argument(
        "--v-correction",
        type=cliargs.positive,
        help="nominal forward-speed correction (thesis Table 3)",
    )
    world = sim.add_argument_group(
        "world simulator (plant flags default to the --config's [plant], else to none)"
    )
    for flag, kind, what in (
        ("--speed-scale", cliargs.positive, "plant forward-speed error (1: none)"),
        ("--start-delay", cliargs.non_negative, "base starts late by this, s"),
        ("--pose-noise", cliargs.non_negative, "mocap position noise, m"),
    ):
        world.add_argument(flag, type=kind, help=what)
    world.add_argument(
        "--bump-period",
        type=cliargs.non_negative,
        default=0.0,
        help="periodic floor bumps, s (0: none)",
    )
    world.add_argument(
        "--kobuki-latency",
        type=cliargs.non_negative,
        default=0.0,
        help="firmware command latency, s",
    )
    world.add_argument("--natnet-version", default="4.1", choices=["3.0", "4.0", "4.1", "4.2"])
    sim.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    sim.set_defaults(func=cmd_sim)

    simulate = sub.add_parser(
        "simulate",
        help="the controller against the in-process plant, faster than real time",
        description="Run the daemon's controller on a gain table from an initial pose against the "
        "noise-free in-process plant, and print the run summary.",
    )
    simulate.add_argument("--table", required=True, help="gain table path or builtin:NAME")
    simulate.add_argument(
        "--x0",
        type=cliargs.pose,
        help="initial pose X,Y,THETA (m, m, rad); default: the config's plant.start_pose, "
        "else 0.4,0,pi/2",
    )
    simulate.add_argument(
        "--dt",
        type=cliargs.bounded(MIN_DT_S, MAX_DT_S, "s"),
        default=0.01,
        help=f"control period, s, in [{MIN_DT_S:g}, {MAX_DT_S:g}] (default 0.01)",
    )
    simulate.add_argument("--no-gate", action="store_true", help="skip the safe-start-region check")
    simulate.add_argument(
        "--v-correction", type=cliargs.positive, help="nominal forward-speed correction"
    )
    simulate.add_argument(
        "--config",
        type=Path,
        help="config for the controller, the limits and the plant ([plant]: speed scale, "
        "latency, start delay, pose noise, seed, start pose)",
    )
    simulate.add_argument(
        "--json", action="store_true", help="print the summary as one JSON object"
    )
    simulate.set_defaults(func=cmd_simulate)

    stop = sub.add_parser(
        "stop-base",
        help="command the base to stop (ExecStopPost)",
        description=cmd_stop_base.__doc__,
    )
    stop.add_argument("--config", type=Path, required=True, help="the service's TOML config")
    stop.set_defaults(func=cmd_stop_base)
    benchreport.add_parser(sub)
    cli_calibrate.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qbotd`` console script."""
    parser = make_parser()
    args = parser.parse_args(cliargs.pose_argv(argv))
    logging.basicConfig(
        level=logging.DEBUG
        if args.verbose
        else logging.WARNING
        if getattr(args, "json", False)
        else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        status: int = args.func(args)
    except (ConfigError, GainsError) as exc:
        print(f"qbotd {args.command}: {exc}", file=sys.stderr)
        return 2
    except StartupError as exc:
        print(f"qbotd {args.command}: cannot start: {exc}", file=sys.stderr)
        return 1
    return status
