"""``qbotd sim`` and ``qbotd simulate``: the world-simulator job and the in-process batch run.

Both take the plant imperfections of qbotd.sim.plant_flags (flag over ``[plant]``) and print the
run summary with the run judged on the plant's true pose beside it (qbotd.sim.truth).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from drivers import cliargs
from qbotd.cli.fleet import add_fleet_flags
from qbotd.cli.helpfmt import ExampleHelpFormatter
from qbotd.config import Config, load_config
from qbotd.control import table_load as tableload
from qbotd.control.table_source import builtin_names
from qbotd.sim.inprocess import MAX_DT_S, MIN_DT_S
from qbotd.sim.plant_flags import add_plant_flags, plant_from_args, world_arguments
from qbotd.telemetry.endpoints import listen_endpoint

__all__ = ["DEFAULT_TABLE", "add_parsers", "cmd_sim", "cmd_simulate", "print_summary"]

DEFAULT_TABLE = "builtin:circle_r0.5_T9"
_TRUTH_SLACK_S = 30.0  # ticks kept beyond the run's horizon and motion timeout (idle, waits)


def print_summary(result: dict[str, Any], as_json: bool) -> None:
    """One JSON object, or one aligned ``key  value`` line per field."""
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


def _config(args: argparse.Namespace) -> Config:
    """The --config (else the defaults) with the plant flags over its [plant]."""
    config = load_config(args.config) if args.config else Config()
    config = config.replace(plant=plant_from_args(config.plant, args))
    if args.v_correction is not None:
        config = config.replace(run__v_correction=args.v_correction)
    if getattr(args, "view", False):
        config = config.replace(recording__view=True)
    return config


def cmd_simulate(args: argparse.Namespace) -> int:
    """Batch simulation against the in-process plant."""
    from qbotd.sim.inprocess import simulate

    config = _config(args)
    table = tableload.open_gains(args.table, config, ".")
    result = simulate(table, args.x0, dt_s=args.dt, config=config, check_gate=not args.no_gate)
    if result.refused is not None:
        print(f"qbotd simulate: start refused: {result.refused}", file=sys.stderr)
        return 1
    summary = result.summary.to_dict() if result.summary else {}
    summary.pop("samples", None)
    truth = result.truth.to_dict() if result.truth else {}
    print_summary({**summary, **truth, "mode": result.mode, "reason": result.reason}, args.json)
    return 0 if result.mode == "finished" else 1


def cmd_sim(args: argparse.Namespace) -> int:
    """The main job: daemon + world simulator over a pty and loopback UDP."""
    from qbotd.runtime.service import Service
    from qbotd.sim.truth import NO_TRUTH
    from qbotd.sim.world_job import sim_config, world_process
    from qbotd.sim.world_truth import TickLog, run_window, sim_truth

    if args.view and args.no_record:
        print("qbotd sim: --view streams the recording; drop --no-record", file=sys.stderr)
        return 2
    if args.view:  # the address a viewer connects to, on stderr even with --json
        logging.getLogger("qbotd.recording.live").setLevel(logging.INFO)
    base = _config(args)
    if args.robots is not None:
        from qbotd.cli.fleet import cmd_fleet

        return cmd_fleet(args, base)
    if args.robot_id:
        base = base.replace(daemon__robot_id=args.robot_id)
    table = tableload.open_gains(args.table, base, ".")
    world_args = world_arguments(base.plant, x0=args.x0) + ["--version", args.natnet_version]
    with world_process(world_args) as world:
        config = sim_config(
            world,
            base=base,
            zenoh_listen=args.zenoh_listen,
            telemetry=not args.no_telemetry,
            record=not args.no_record,
            duration_s=args.duration or 0.0,
        )
        if args.rate is not None:
            config = config.replace(daemon__rate_hz=args.rate)
        horizon_s = table.duration + config.run.motion_timeout_s + _TRUTH_SLACK_S
        ticks = TickLog(int(horizon_s * config.daemon.rate_hz))
        service = Service(
            config,
            table,
            table_name=args.table,
            record_path=args.record,
            exit_after_run=True,
            extra_outputs=[ticks],
        )
        result = service.run()
        world.stop()  # it writes its truth as it exits
        track, pickups = world.truth_track(), world.pickups()
    if result.refusal is not None:
        print(f"qbotd sim: start {result.refusal}", file=sys.stderr)
        return 1
    summary = result.summary.to_dict() if result.summary else {"settle_time_s": None}
    summary.pop("samples", None)
    limit_s = config.run.max_duration_s
    window = run_window(result.events, min(table.duration, limit_s or table.duration))
    truth = NO_TRUTH.to_dict()  # the same keys whatever happened
    if window is not None and len(track) >= 2:
        truth = sim_truth(
            track,
            table,
            window,
            configured_latency_s=base.plant.actuation_latency_s,
            pickups=pickups,
            ticks=ticks.rows(),
        ).to_dict()
    loop = result.loop
    out = {
        **summary,
        **truth,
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
    print_summary(out, args.json)
    if result.recordings and not args.json:
        print(
            f"\nrecording written to {result.recordings[0]}\n"
            f"open it with: rerun {result.recordings[0]}"
        )
    return 0 if result.mode == "finished" else 1


def _add_sim(sub: Any) -> None:
    sim = sub.add_parser(
        "sim",
        help="the thesis's default case against the world simulator (the main job)",
        description="Start the world simulator (simulated Kobuki firmware on a pty, simulated "
        "Motive server on loopback UDP), run the daemon against it through the real drivers on "
        "r = 0.5 m, T = 9 s, 3 laps from (0.4, 0, pi/2), and print the run summary with the "
        "same figures on the world's true pose (truth_*) and its effective actuation latency. "
        "The --config's [plant] section shapes the simulated robot where no flag says otherwise.",
        epilog="example, watching the run live in a second terminal:\n"
        "  qbotd sim --view\n"
        "  rerun rerun+http://127.0.0.1:9877/proxy    # the address qbotd sim printed",
        formatter_class=ExampleHelpFormatter,
    )
    sim.add_argument(
        "--table",
        default=DEFAULT_TABLE,
        help=f"gain table (default {DEFAULT_TABLE}; builtins: {', '.join(builtin_names())})",
    )
    add_start_flags(sim, dt=False)  # real time: the period is the config's [daemon] rate_hz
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
        "--view",
        action="store_true",
        help="also serve the run live to Rerun viewers while it is written (the address, "
        "on stderr, is the config's [recording] view_host and view_port, default "
        "127.0.0.1:9877; connect with: rerun ADDRESS)",
    )
    sim.add_argument(
        "--zenoh-listen",
        type=listen_endpoint,
        help="zenoh endpoint to listen on (default tcp/127.0.0.1:7447; with --robots: where "
        "the fleet's router listens, default a free loopback port, printed at start)",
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
    add_plant_flags(sim, world=True)
    sim.add_argument(
        "--natnet-version", default="4.1", choices=["3.0", "4.0", "4.1", "4.2"],
        help="the simulated Motive's bitstream (default 4.1)",
    )  # fmt: skip
    sim.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_fleet_flags(sim)
    sim.set_defaults(func=cmd_sim)


def add_start_flags(parser: argparse.ArgumentParser, *, dt: bool = True) -> None:
    """``--x0`` and (dt) ``--dt``: where a simulated run starts and its control period, the
    same for ``qbotd sim`` (no --dt), ``qbotd simulate`` and ``qbotd compare-gains``."""
    parser.add_argument(
        "--x0",
        type=cliargs.pose,
        help="initial pose X,Y,THETA (m, m, rad); default: the config's plant.start_pose, "
        "else 0.4,0,pi/2",
    )
    if dt:
        parser.add_argument(
            "--dt",
            type=cliargs.bounded(MIN_DT_S, MAX_DT_S, "s"),
            default=0.01,
            help=f"control period, s, in [{MIN_DT_S:g}, {MAX_DT_S:g}] (default 0.01)",
        )


def _add_simulate(sub: Any) -> None:
    simulate = sub.add_parser(
        "simulate",
        help="the controller against the in-process plant, faster than real time",
        description="Run the daemon's controller on a gain table from an initial pose against the "
        "in-process plant (perfect unless [plant] or the flags say otherwise), and print the "
        "run summary with the same figures on the plant's true pose (truth_*).",
    )
    simulate.add_argument("--table", required=True, help="gain table path or builtin:NAME")
    add_start_flags(simulate)
    simulate.add_argument("--no-gate", action="store_true", help="skip the safe-start-region check")
    simulate.add_argument(
        "--v-correction", type=cliargs.positive, help="nominal forward-speed correction"
    )
    simulate.add_argument(
        "--config",
        type=Path,
        help="config for the controller, the limits and the plant ([plant]: speed and turn-rate "
        "scale, latency, start delay, pose and angle noise, lost frames, seed, start pose)",
    )
    add_plant_flags(simulate, world=False)
    simulate.add_argument(
        "--json", action="store_true", help="print the summary as one JSON object"
    )
    simulate.set_defaults(func=cmd_simulate)


def add_parsers(sub: Any) -> None:
    """Add ``sim`` and ``simulate`` to the subcommands ``sub``."""
    _add_sim(sub)
    _add_simulate(sub)
