"""``qbotd router [--config FILE] [--listen ENDPOINT]``: a zenoh router (qbotd.telemetry.router).

It prints ``READY <endpoint>`` on stdout once listening (and tells systemd READY=1 under
``Type=notify``), logs sessions joining and leaving, and stops within a second on SIGTERM or
SIGINT.

Exit status: 0 stopped by a signal, 1 the router could not open (a listen address taken),
2 a bad config file or endpoint.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from pathlib import Path
from types import FrameType
from typing import Any

__all__ = ["add_parser", "cmd_router"]

logger = logging.getLogger("qbotd.router")

EPILOG = """\
examples:
  qbotd router --listen tcp/127.0.0.1:7447
  qbotd router --config /etc/qbotd/fleet-router.json5     (deploy/FLEET.md)
  qbotctl --connect tcp/127.0.0.1:7447 list
"""


def cmd_router(args: argparse.Namespace) -> int:
    """Open the router, say READY, wait for a signal, close."""
    # Owner: the signal handlers (main thread) set them; the main thread waits on `stop`.
    stop = threading.Event()
    received: list[int] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        received.append(signum)
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        return _serve(args, stop, received)
    finally:  # main() may run in a process that goes on (the tests)
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _serve(args: argparse.Namespace, stop: threading.Event, received: list[int]) -> int:
    from qbotd.runtime.notify import Notifier
    from qbotd.telemetry import router
    from qbotd.telemetry.errors import TelemetryConfigError, TelemetryError

    try:
        config = router.router_config(args.listen or None, args.config)
        endpoints = router.listen_endpoints(config)
        session = router.open_configured(config)
    except TelemetryConfigError as exc:
        print(f"qbotd router: {exc}", file=sys.stderr)
        return 2
    except TelemetryError as exc:  # EndpointInUseError, or zenoh's own refusal
        print(f"qbotd router: {exc}", file=sys.stderr)
        return 1
    notifier = Notifier.from_env()  # systemd's Type=notify; a no-op elsewhere
    try:
        listener = router.log_sessions(session)  # referenced until the session closes
        shown = " ".join(endpoints)
        logger.info("zenoh router %s listening on %s", session.zid(), shown)
        print(f"{router.READY} {shown}", flush=True)
        notifier.ready(f"listening on {shown}")
        stop.wait()
        logger.info("%s: stopping", signal.Signals(received[0]).name)
        notifier.stopping()
        del listener
    finally:
        session.close()  # type: ignore[no-untyped-call]
        notifier.close()
    return 0


def add_parser(sub: Any) -> None:
    """Register ``qbotd router`` on the CLI's subparsers."""
    parser = sub.add_parser(
        "router",
        help="a zenoh router for several robots and their clients",
        description="Run a zenoh router (eclipse-zenoh in router mode) with a lab config of "
        "deploy/zenoh/ (authentication, access control); daemons and tools connect to it as "
        "clients. Prints 'READY <endpoint>' on stdout once listening; stops on SIGTERM or "
        "SIGINT. Without --config: listens on tcp/127.0.0.1:7447, no authentication.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--config", type=Path, default=None,
                        help="zenoh JSON5 config (e.g. deploy/zenoh/router.json5)")  # fmt: skip
    parser.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                        help="listen here instead of the config's endpoints (repeatable), "
                        "e.g. tcp/0.0.0.0:7447")  # fmt: skip
    parser.set_defaults(func=cmd_router)
