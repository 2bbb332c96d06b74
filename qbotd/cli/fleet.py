"""``qbotd sim --robots N [--formation follow|concentric] [--id NAME]``: the fleet's flags and
its printing (the job is qbotd.sim.fleet_job)."""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from typing import Any

from qbotd.config import Config
from qbotd.sim.fleet_config import FleetRunParams
from qbotd.sim.fleet_formation import FORMATIONS, FormationError
from qbotd.sim.plant_flags import world_arguments

__all__ = ["add_fleet_flags", "cmd_fleet"]


MAX_ROBOTS = 64


def _robots(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if not 1 <= n <= MAX_ROBOTS:
        raise argparse.ArgumentTypeError(f"must be in [1, {MAX_ROBOTS}], got {n}")
    return n


def add_fleet_flags(parser: argparse.ArgumentParser) -> None:
    """``--robots``, ``--formation`` and ``--id`` on ``qbotd sim``."""
    parser.add_argument(
        "--robots",
        type=_robots,
        help="a fleet: N robots in one world, a zenoh router and N daemons (qbotd run) in "
        "their own processes, ids qbot1 ... qbotN and rigid bodies 1 ... N; prints one "
        "summary per robot and the fleet's (--json: {\"robots\": [...], \"fleet\": {...}})",
    )
    parser.add_argument(
        "--formation",
        choices=FORMATIONS,
        default="follow",
        help="with --robots: follow (default: evenly around the table's circle, phases "
        "2 pi k / N, following each other) or concentric (one shipped circle table each)",
    )
    parser.add_argument(
        "--id",
        dest="robot_id",
        help="the robot id ([daemon] robot_id) of a single robot; with --robots N, N ids "
        "separated by commas",
    )


# qbotd sim's flags a fleet cannot honour, and why (refused, never silently ignored).
_NOT_FOR_FLEETS = (
    ("record", "--record", "a fleet's daemons write no recordings; record the fleet over "
     "zenoh with: qbotctl --connect <the router> record --out fleet.rrd"),
    ("view", "--view", "a fleet's daemons write no recordings to view; record the fleet "
     "with qbotctl record"),
    ("no_telemetry", "--no-telemetry", "a fleet starts and watches its daemons through zenoh"),
)  # fmt: skip


def fleet_flag_error(args: argparse.Namespace) -> str | None:
    """Why these ``qbotd sim`` flags cannot go with ``--robots`` (None: they can)."""
    for dest, flag, why in _NOT_FOR_FLEETS:
        if getattr(args, dest, None):
            return f"{flag} with --robots: {why}"
    return None


def cmd_fleet(args: argparse.Namespace, config: Config) -> int:
    """Run the fleet and print its summaries."""
    from qbotd.runtime.driver_factory import StartupError
    from qbotd.sim.fleet_job import FleetOptions, run_fleet
    from qbotd.sim.fleet_router import free_endpoint

    error = fleet_flag_error(args)
    if error is not None:
        print(f"qbotd sim: {error}", file=sys.stderr)
        return 2
    # --zenoh-listen: where the fleet's router listens (others connect there), else a free port
    router = args.zenoh_listen or free_endpoint()
    print(f"qbotd sim: the fleet's zenoh router listens on {router} "
          f"(qbotctl --connect {router} list, status, watch, record)", file=sys.stderr)  # fmt: skip

    ids = tuple(args.robot_id.split(",")) if args.robot_id else None
    x0 = None if args.x0 is None else (args.x0.x_m, args.x0.y_m, args.x0.theta_rad)
    params = FleetRunParams(
        rate_hz=args.rate or config.daemon.rate_hz,
        duration_s=args.duration or 0.0,
        v_correction=config.run.v_correction,
    )
    # The plant flags shape every robot of the world; each robot's pose comes from --robot.
    world = [a for a in world_arguments(config.plant) if not a.startswith("--x0=")]
    opts = FleetOptions(
        robots=args.robots, formation=args.formation, table=args.table, x0=x0, ids=ids,
        run=params, world_args=(*world, "--version", args.natnet_version), router=router,
        base_config=tomllib.loads(args.config.read_text()) if args.config else None,
    )  # fmt: skip
    try:
        result = run_fleet(opts)
    except FormationError as exc:
        print(f"qbotd sim: {exc}", file=sys.stderr)
        return 2
    except StartupError as exc:
        print(f"qbotd sim: cannot start the fleet: {exc}", file=sys.stderr)
        return 1
    _print(result, args.json)
    fleet = result["fleet"]
    return 0 if fleet["finished"] == fleet["robots"] else 1


def _print(result: dict[str, Any], as_json: bool) -> None:
    from qbotd.cli.sim import print_summary

    if as_json:
        print(json.dumps(result))
        return
    for robot in result["robots"]:
        print_summary(robot, False)
        print()
    print("fleet")
    print_summary(result["fleet"], False)
