"""The fleet's zenoh router, in a child process: ``python -m qbotd.sim.fleet_router --listen EP``.

A zenoh session in router mode on one loopback endpoint, multicast and gossip scouting
off, that prints ``READY <endpoint>`` and serves until SIGTERM or SIGINT. ``qbotd sim
--robots N`` runs one, and its daemons and its own client connect to it. (The lab's router
with authentication and access control is ``qbotd router``; this one is the simulation's.)
"""

from __future__ import annotations

import argparse
import json
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from qbotd.runtime.driver_factory import StartupError
from qbotd.sim.fleet_world import await_line, terminate

__all__ = ["Router", "free_endpoint", "main", "router_process"]

READY_TIMEOUT_S = 10.0


def free_endpoint() -> str:
    """A TCP endpoint on a free loopback port."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


class Router:
    """The router process: started at once, :meth:`ready` awaited later (it starts beside
    the world), stopped with a bound."""

    def __init__(self, endpoint: str) -> None:
        self.endpoint = endpoint
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "qbotd.sim.fleet_router", "--listen", endpoint],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, text=True, bufsize=1,
        )  # fmt: skip

    def ready(self) -> None:
        """Wait for its READY line (raises StartupError)."""
        line = await_line(self.proc, "READY ", READY_TIMEOUT_S, "zenoh router")
        if line.split()[1:2] != [self.endpoint]:
            raise StartupError(f"zenoh router announced {line.strip()!r}, not {self.endpoint}")


@contextmanager
def router_process(endpoint: str) -> Iterator[Router]:
    """Start the router on ``endpoint``; stop it when the block ends. Call ``ready()``."""
    router = Router(endpoint)
    try:
        yield router
    finally:
        terminate(router.proc)


def main(argv: list[str] | None = None) -> int:
    """Serve until a signal."""
    import zenoh

    p = argparse.ArgumentParser(prog="python -m qbotd.sim.fleet_router")
    p.add_argument("--listen", required=True, help="endpoint, e.g. tcp/127.0.0.1:7447")
    args = p.parse_args(argv)
    config = zenoh.Config.from_json5(
        json.dumps({
            "mode": "router",
            "listen": {"endpoints": [args.listen]},
            "connect": {"endpoints": []},
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        })
    )  # fmt: skip
    stop = threading.Event()

    def on_signal(_sig: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    session = zenoh.open(config)
    print(f"READY {args.listen}", flush=True)
    try:
        while not stop.wait(0.2):
            pass
    finally:
        session.close()  # type: ignore[no-untyped-call]
    return 0


if __name__ == "__main__":
    sys.exit(main())
