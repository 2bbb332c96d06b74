"""CLI: ``python -m drivers.natnet.sim`` streams one rigid body driving a circle."""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from typing import IO, Final

from drivers import cliargs
from drivers.hal import Pose2D
from drivers.natnet.protocol import SUPPORTED_VERSIONS, NatNetVersion
from drivers.natnet.sim.faults import FaultOptions
from drivers.natnet.sim.server import MotiveServer
from drivers.natnet.sim.truth import CircleTruth
from drivers.threads import NamedThread

STDIN_HELP: Final = """\
runtime commands, one per line on stdin (each answered "OK <command>" or "ERROR <reason>"):
  dropout S      tracking lost for S seconds (valid bit cleared, pose frozen)
  silence S      no frames at all for S seconds
  remove         take the rigid body out of frames and descriptions
  restore        put it back
  noise on|off   switch the configured noise
  quit           stop and exit 0

Prints "READY command=HOST:PORT data=PORT mode=unicast|multicast version=X.Y rate=HZ
rigid_body=ID" once serving; exits 0 on SIGTERM or SIGINT. Truth: counter-clockwise circle
from (R, 0) at t = 0 (the READY time), theta = pi/2 + 2 pi t / T; frame n has t = n / rate.
from drivers.threads import NamedThread
"""


def _version(text: str) -> NatNetVersion:
    try:
        version = NatNetVersion.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    if version not in SUPPORTED_VERSIONS:
        raise argparse.ArgumentTypeError(f"unsupported NatNet version {text}")
    return version


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line."""
    p = argparse.ArgumentParser(
        prog="python -m drivers.natnet.sim",
        description="Simulated OptiTrack Motive server on loopback: NatNet handshake, server "
        "info, model definitions and frames of one rigid body driving a circle.",
        epilog=STDIN_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--command-port", type=cliargs.port, required=True, help="command port (0: any free)"
    )
    p.add_argument(
        "--data-port", type=cliargs.port, default=1511, help="multicast data port (1511)"
    )
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (127.0.0.1)")
    p.add_argument("--multicast", metavar="GROUP", help="multicast to GROUP (default: unicast)")
    p.add_argument(
        "--version", type=_version, default=NatNetVersion(4, 1), help="bitstream X.Y (4.1)"
    )
    p.add_argument("--rate", type=cliargs.positive, default=120.0, help="frame rate in Hz (120)")
    p.add_argument("--rigid-body-id", type=int, default=1, help="streaming id (1)")
    p.add_argument("--radius", type=cliargs.positive, default=0.5, help="circle radius in m (0.5)")
    p.add_argument("--period", type=cliargs.positive, default=9.0, help="circle period in s (9)")
    p.add_argument("--height", type=float, default=0.12, help="marker height in m (0.12)")
    p.add_argument("--latency", type=cliargs.non_negative, default=0.005, help="exposure-to-send s")
    p.add_argument("--seed", type=int, default=0, help="seed of all random faults (0)")
    p.add_argument("--position-noise", type=cliargs.non_negative, default=0.0, help="sigma in m")
    p.add_argument("--angle-noise", type=cliargs.non_negative, default=0.0, help="sigma in rad")
    p.add_argument("--dropout-probability", type=cliargs.probability, default=0.0, help="per frame")
    p.add_argument("--dropout-duration", type=cliargs.non_negative, default=0.2, help="s (0.2)")
    p.add_argument("--drop", type=cliargs.probability, default=0.0, help="frame loss probability")
    p.add_argument(
        "--duplicate", type=cliargs.probability, default=0.0, help="duplicate probability"
    )
    p.add_argument("--reorder", type=cliargs.probability, default=0.0, help="reorder probability")
    p.add_argument(
        "--client-timeout", type=cliargs.positive, default=5.0, help="unicast keep-alive s"
    )
    p.add_argument("--truth-log", metavar="PATH", help="write one JSON line of truth per frame")
    p.add_argument("-v", "--verbose", action="store_true", help="log to stderr")
    args = p.parse_args(argv)
    if args.multicast is not None and args.data_port == 0:
        p.error("--multicast needs a concrete --data-port")
    return args


def _command(server: MotiveServer, line: str, stop: threading.Event) -> str:
    words = line.split()
    if not words:
        return ""
    verb, rest = words[0], words[1:]
    try:
        if verb in ("dropout", "silence") and len(rest) == 1:
            duration_s = cliargs.non_negative(rest[0])
            (server.dropout if verb == "dropout" else server.silence)(duration_s)
        elif verb == "remove" and not rest:
            server.remove_body()
        elif verb == "restore" and not rest:
            server.restore_body()
        elif verb == "noise" and rest in (["on"], ["off"]):
            server.set_noise(rest[0] == "on")
        elif verb == "quit" and not rest:
            stop.set()
        else:
            return f"ERROR unknown command: {line.strip()}"
    except (ValueError, argparse.ArgumentTypeError) as exc:
        return f"ERROR {exc}"
    return f"OK {line.strip()}"


def _read_commands(server: MotiveServer, stop: threading.Event, lock: threading.Lock) -> None:
    for line in sys.stdin:
        reply = _command(server, line, stop)
        if reply:
            with lock:
                print(reply, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Run the simulator until SIGTERM, SIGINT or "quit"."""
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, stream=sys.stderr)
    log_file: IO[str] | None = open(args.truth_log, "w") if args.truth_log else None  # noqa: SIM115
    print_lock = threading.Lock()

    def truth_log(frame: int, t_s: float, pose: Pose2D) -> None:
        if log_file is not None:
            record = {
                "frame": frame,
                "t": t_s,
                "x": pose.x_m,
                "y": pose.y_m,
                "theta": pose.theta_rad,
            }
            log_file.write(json.dumps(record) + "\n")
            log_file.flush()

    faults = FaultOptions(
        position_noise_m=args.position_noise, angle_noise_rad=args.angle_noise,
        dropout_probability=args.dropout_probability, dropout_duration_s=args.dropout_duration,
        drop_probability=args.drop, duplicate_probability=args.duplicate,
        reorder_probability=args.reorder,
    )  # fmt: skip
    server = MotiveServer(
        CircleTruth(args.radius, args.period), command_port=args.command_port,
        data_port=args.data_port, multicast_group=args.multicast, host=args.host,
        version=args.version, rate_hz=args.rate, rigid_body_id=args.rigid_body_id,
        height_m=args.height, latency_s=args.latency, seed=args.seed, faults=faults,
        client_timeout_s=args.client_timeout, truth_log=truth_log if log_file else None,
    )  # fmt: skip
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        server.start()
    except OSError as exc:
        print(f"error: cannot serve on {args.host}:{args.command_port}: {exc}", file=sys.stderr)
        return 1
    try:
        host, port = server.command_address
        mode = "multicast" if args.multicast else "unicast"
        with print_lock:
            print(
                f"READY command={host}:{port} data={args.data_port} mode={mode} "
                f"version={server.version} rate={args.rate:g} rigid_body={args.rigid_body_id}",
                flush=True,
            )
        reader = NamedThread(
            target=_read_commands, args=(server, stop, print_lock), name="motive-stdin", daemon=True
        )
        reader.start()
        while not stop.wait(0.2):
            pass
    finally:
        server.stop()
        if log_file is not None:
            log_file.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
