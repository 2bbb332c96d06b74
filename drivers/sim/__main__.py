"""``python -m drivers.sim``: the world simulator as a process, for the daemon and for tests.

It prints one line ``READY <pty device> <natnet command port> base=<URL> pose=<URL>`` on
stdout when serving (the URLs are the daemon's ``[drivers] base`` and ``pose`` for this world;
with ``--robot`` given N times, a fleet: N pairs, robot k's base on the pty ``<link>-k``
and its pose rigid body k of the one Motive stream),
reads fault commands from stdin, and exits cleanly on SIGTERM, SIGINT or ``quit``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import signal
import sys
import threading
from pathlib import Path
from types import FrameType

from drivers import cliargs
from drivers.hal import Pose2D
from drivers.kobuki.mock.control import ControlError, apply_line
from drivers.kobuki.standby import MAX_STANDBY_S
from drivers.sim.world import (
    DEFAULT_STANDBY_S,
    MAX_PACER_START_S,
    PACER_START_S,
    WorldParams,
    WorldSim,
)
from drivers.threads import NamedThread

COMMANDS = """\
stdin commands (one per line; answered "OK ..." or "ERROR ..." on stdout):
  kobuki <line>        a Kobuki firmware command (see python -m drivers.kobuki.mock --help),
                       e.g. "kobuki bumper press", "kobuki unplug 1.0", "kobuki silence 0.5"
  mocap dropout S      tracking lost (valid bit cleared) for S seconds
  mocap silence S      no mocap frames at all for S seconds
  mocap remove|restore the rigid body disappears from / returns to the stream
  truth                print the plant's true pose as JSON
  quit                 stop and exit
"""


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line."""
    p = argparse.ArgumentParser(
        prog="python -m drivers.sim",
        description="World simulator: one plant behind a simulated Kobuki firmware (pty) and "
        "a simulated Motive server (UDP on loopback).",
        epilog=COMMANDS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--link", required=True, help="path of the Kobuki pty symlink to create")
    p.add_argument("--command-port", type=int, default=0, help="NatNet command port (0: free)")
    p.add_argument("--data-port", type=int, default=1511, help="NatNet data port (multicast)")
    p.add_argument("--multicast", help="multicast group (default: unicast)")
    p.add_argument("--version", default="4.1", choices=["3.0", "4.0", "4.1", "4.2"])
    p.add_argument("--mocap-rate", type=float, default=120.0, help="mocap frames per second")
    p.add_argument("--rigid-body-id", type=int, default=1)
    p.add_argument(
        "--x0", type=cliargs.pose, default=Pose2D(0.4, 0.0, math.pi / 2), help="X,Y,THETA"
    )
    plant = p.add_argument_group("plant imperfections (SI units; all off by default)")
    plant.add_argument(
        "--speed-scale", type=cliargs.positive, default=1.0, help="driven / commanded forward speed"
    )
    plant.add_argument(
        "--omega-scale", type=cliargs.positive, default=1.0, help="driven / commanded turn rate"
    )
    plant.add_argument(
        "--kobuki-latency",
        "--actuation-latency",
        dest="kobuki_latency",
        type=cliargs.non_negative,
        default=0.0,
        help="actuation latency, s (command read by the firmware to wheels moving)",
    )
    for flag, what in (("--start-delay", "late start, s"), ("--pose-noise", "mocap noise, m")):
        plant.add_argument(flag, type=cliargs.non_negative, default=0.0, help=what)
    plant.add_argument(
        "--angle-noise", type=cliargs.non_negative, default=0.0, help="mocap noise, rad"
    )
    plant.add_argument(
        "--drop", type=cliargs.probability, default=0.0, help="fraction of mocap frames lost"
    )
    plant.add_argument(
        "--bump-period", type=cliargs.non_negative, default=0.0, help="floor bumps, s (0: none)"
    )
    p.add_argument(
        "--robot",
        action="append",
        type=cliargs.pose,
        default=[],
        metavar="X,Y,THETA",
        help="a fleet: one robot at this start pose per --robot (robot k: rigid body k, pty "
        "<link>-k, logs <log>-k; --x0 and --rigid-body-id then do not apply)",
    )
    p.add_argument("--truth-log", help="on exit, write the true track here (drivers.sim.tracklog)")
    p.add_argument("--pickup-log", help="on exit, write the firmware's command pickups here")
    p.add_argument(
        "--standby", type=cliargs.bounded(0.0, MAX_STANDBY_S, "s"), default=DEFAULT_STANDBY_S,
        metavar="S",
        help="while this simulator's process is stalled (a frozen vCPU, the GIL held by a "
        "stalled thread), a standby process carries the base's feedback on for at most S "
        f"seconds, as a real base never stops streaming (default {DEFAULT_STANDBY_S}; 0: none; "
        f"at most {MAX_STANDBY_S})",
    )
    p.add_argument(
        "--pacer-start-timeout", type=cliargs.bounded(0.0, MAX_PACER_START_S, "s"),
        default=PACER_START_S, metavar="S",
        help="READY waits at most S seconds for every base's standby pacer to serve, then "
        f"warns and goes on (default {PACER_START_S:g}; 0: do not wait; at most "
        f"{MAX_PACER_START_S:g}, below the READY line's limit)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-v", "--verbose", action="store_true", help="log to stderr")
    args = p.parse_args(cliargs.pose_argv(argv, (*cliargs.POSE_FLAGS, "--robot")))
    if args.drop >= 1.0:
        p.error("--drop must be < 1 (every frame lost is no mocap at all)")
    return args


def _command(world: WorldSim, line: str, stop: threading.Event) -> str:
    words = line.split()
    if not words:
        return ""
    head, rest = words[0], words[1:]
    try:
        if head == "kobuki":
            out = apply_line(world.firmware, " ".join(rest))
            return out if out is not None else f"OK {line.strip()}"
        if head == "mocap" and len(rest) == 2 and rest[0] in ("dropout", "silence"):
            seconds = cliargs.non_negative(rest[1])
            (world.motive.dropout if rest[0] == "dropout" else world.motive.silence)(seconds)
        elif head == "mocap" and rest in (["remove"], ["restore"]):
            (world.motive.remove_body if rest == ["remove"] else world.motive.restore_body)()
        elif head == "truth" and not rest:
            p = world.truth()
            return json.dumps({"x": p.x_m, "y": p.y_m, "theta": p.theta_rad})
        elif head == "quit" and not rest:
            stop.set()
        else:
            return f"ERROR unknown command: {line.strip()}"
    except (ControlError, ValueError, argparse.ArgumentTypeError) as exc:
        return f"ERROR {exc}"
    return f"OK {line.strip()}"


def _numbered(path: str | None, k: int) -> str | None:
    """Robot k's file in a fleet: ``dir/name-k.ext``."""
    if path is None:
        return None
    p = Path(path)
    return str(p.with_name(f"{p.stem}-{k}{p.suffix}"))


def _world(args: argparse.Namespace) -> WorldSim:
    """The world the command line asks for: one robot, or (--robot given) a fleet."""
    major, minor = (int(v) for v in args.version.split("."))
    params = WorldParams(
        link_path=args.link,
        command_port=args.command_port,
        data_port=args.data_port,
        multicast_group=args.multicast,
        natnet_version=(major, minor),
        mocap_rate_hz=args.mocap_rate,
        rigid_body_id=args.rigid_body_id,
        start_pose=args.x0,
        forward_speed_scale=args.speed_scale,
        omega_scale=args.omega_scale,
        # Applied by the plant, exactly; the firmware's own option would round it up to
        # its next 20 ms tick (WorldParams.kobuki_latency_s).
        actuation_latency_s=args.kobuki_latency,
        start_delay_s=args.start_delay,
        pose_noise_m=args.pose_noise,
        pose_noise_rad=args.angle_noise,
        drop_fraction=args.drop,
        bump_period_s=args.bump_period,
        seed=args.seed,
        truth_log=args.truth_log,
        pickup_log=args.pickup_log,
        standby_s=args.standby,
        pacer_start_s=args.pacer_start_timeout,
    )
    if not args.robot:
        return WorldSim(params)
    fleet = [
        dataclasses.replace(
            params, link_path=str(_numbered(args.link, k)), rigid_body_id=k, start_pose=pose,
            seed=args.seed + k - 1, truth_log=_numbered(args.truth_log, k),
            pickup_log=_numbered(args.pickup_log, k),
        )  # fmt: skip
        for k, pose in enumerate(args.robot, start=1)
    ]
    return WorldSim(fleet[0], others=[WorldSim(p) for p in fleet[1:]])


def main(argv: list[str] | None = None) -> int:
    """Run until SIGTERM, SIGINT or ``quit``."""
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, stream=sys.stderr)
    world = _world(args)
    stop = threading.Event()

    def on_signal(_sig: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        world.start()
    except OSError as exc:
        print(f"python -m drivers.sim: cannot start: {exc}", file=sys.stderr)
        return 1
    lock = threading.Lock()
    print(f"READY {world.device_path} {world.command_port} {world.ready_urls()}", flush=True)

    def read_commands() -> None:
        for line in sys.stdin:
            reply = _command(world, line, stop)
            if reply:
                with lock:
                    print(reply, flush=True)
            if stop.is_set():
                return

    NamedThread(target=read_commands, name="world-stdin", daemon=True).start()
    try:
        while not stop.wait(0.2):
            pass
    finally:
        world.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
