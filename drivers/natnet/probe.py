"""CLI: ``python -m drivers.natnet.probe`` prints one JSON object per NatNet frame of one body."""

from __future__ import annotations

import argparse
import json
import logging
import queue
import sys
import time

from drivers.natnet.addresses import NatNetAddressError
from drivers.natnet.client import NatNetClient
from drivers.natnet.frame import FrameOfData
from drivers.natnet.protocol import DEFAULT_DATA_PORT
from drivers.pose.projection import GroundProjection, UpAxis


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line."""
    p = argparse.ArgumentParser(
        prog="python -m drivers.natnet.probe",
        description="Connect to a Motive server (unicast unless --multicast) and print one JSON "
        "object per frame: frame, x, y, yaw (world ground frame, metres/radians), valid, "
        "natnet_version, timestamp_s, latency_s (mid-exposure to reception: the server's "
        "timestamps plus 0.5 ms of network, or the fixed 10 ms when the stream has none), "
        "latency_source (server|fixed), gaps, foreign (datagrams not from the server, dropped). "
        "x, y, yaw are null when tracking is invalid. Exits 0 after --count frames; exits 1 "
        "with a diagnosis when none arrive in --timeout.",
    )
    p.add_argument("--server", required=True, help="Motive's address")
    p.add_argument("--command-port", type=int, default=1510, help="Motive's command port (1510)")
    p.add_argument("--data-port", type=int, default=DEFAULT_DATA_PORT, help="data port (1511)")
    p.add_argument("--multicast", metavar="GROUP", help="join GROUP instead of unicast")
    p.add_argument("--local-interface", default="127.0.0.1", help="this host's address (127.0.0.1)")
    p.add_argument("--rigid-body-id", type=int, required=True, help="streaming id of the body")
    p.add_argument("--count", type=int, default=10, help="frames to print (10)")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for frames (5)")
    p.add_argument("--z-up", action="store_true", help="Motive streams Z-up (default Y-up)")
    p.add_argument("--yaw-offset", type=float, default=0.0, help="added to the yaw, rad")
    p.add_argument("-v", "--verbose", action="store_true", help="log to stderr")
    args = p.parse_args(argv)
    if args.count < 1:
        p.error("--count must be >= 1")
    if not args.timeout > 0.0:
        p.error("--timeout must be > 0")
    if not all(0 <= port <= 65535 for port in (args.command_port, args.data_port)):
        p.error("ports must be in 0..65535")
    return args


def main(argv: list[str] | None = None) -> int:
    """Print frames until --count, or the diagnosis after --timeout of silence."""
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, stream=sys.stderr)
    projection = GroundProjection(UpAxis.Z if args.z_up else UpAxis.Y, args.yaw_offset)
    frames: queue.Queue[tuple[FrameOfData, float]] = queue.Queue()
    try:
        client = NatNetClient(
            args.server,
            command_port=args.command_port,
            data_port=args.data_port,
            multicast_group=args.multicast,
            local_interface=args.local_interface,
            on_frame=lambda frame, received_s: frames.put((frame, received_s)),
            diagnosis_log_period_s=0.0,  # the probe prints its own diagnosis
        )
    except NatNetAddressError as exc:
        print(f"error: --server: {exc}", file=sys.stderr)
        return 1
    try:
        client.start()
    except OSError as exc:
        print(f"error: cannot open sockets on {args.local_interface}: {exc}", file=sys.stderr)
        return 1
    printed = 0
    deadline = time.monotonic() + args.timeout
    try:
        while printed < args.count:
            try:
                frame, _ = frames.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                break
            body = frame.rigid_body(args.rigid_body_id)
            if body is None:
                continue
            pose = (
                projection.project(body.position, body.orientation) if body.tracking_valid else None
            )
            stats = client.stats()
            latency_s, latency_source = client.latency_of(frame)
            record = {
                "frame": frame.frame_number,
                "x": None if pose is None else pose.x_m,
                "y": None if pose is None else pose.y_m,
                "yaw": None if pose is None else pose.theta_rad,
                "valid": pose is not None,
                "natnet_version": str(frame.version),
                "timestamp_s": frame.timestamp_s,
                "latency_s": latency_s,
                "latency_source": latency_source.value,
                "gaps": stats.gaps,
                "foreign": stats.foreign,
            }
            print(json.dumps(record), flush=True)
            printed += 1
            deadline = time.monotonic() + args.timeout
        if printed < args.count:
            reasons = client.diagnose(args.rigid_body_id) or ["no frames of this rigid body"]
            print(
                f"error: {printed} of {args.count} frames of rigid body {args.rigid_body_id} "
                f"arrived within {args.timeout:g} s from {args.server}:{args.command_port}",
                file=sys.stderr,
            )
            for reason in reasons:
                print(f"  - {reason}", file=sys.stderr)
            return 1
    finally:
        client.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
