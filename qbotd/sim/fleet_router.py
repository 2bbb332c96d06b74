"""The fleet's zenoh router: ``qbotd router`` (qbotd.telemetry.router.RouterProcess) on a
free loopback endpoint, started on a thread of its own so that it comes up beside the
world, and awaited before the daemons start.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from qbotd.runtime.driver_factory import StartupError
from qbotd.telemetry.router import RouterError, RouterProcess

__all__ = ["FleetRouter", "fleet_router", "free_endpoint"]

READY_TIMEOUT_S = 20.0  # a Python start-up on a loaded machine


def free_endpoint() -> str:
    """A TCP endpoint on a free loopback port."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


class FleetRouter:
    """``qbotd router`` starting on thread ``fleet-router-start``, which owns the start;
    :meth:`ready` joins it (then the job's thread owns the process)."""

    def __init__(self, endpoint: str) -> None:
        self.process = RouterProcess(endpoint, ready_timeout_s=READY_TIMEOUT_S)
        self._error: RouterError | None = None
        self._thread = threading.Thread(target=self._start, name="fleet-router-start")
        self._thread.start()

    def _start(self) -> None:
        try:
            self.process.start()
        except RouterError as exc:
            self._error = exc

    def ready(self) -> str:
        """The endpoint, once the router is serving (raises StartupError)."""
        self._thread.join(READY_TIMEOUT_S + 5.0)
        if self._thread.is_alive() or self._error is not None:
            raise StartupError(str(self._error or "qbotd router did not start"))
        return self.process.endpoint

    def close(self) -> None:
        """Stop the router (bounded)."""
        self._thread.join(READY_TIMEOUT_S + 5.0)
        self.process.close()


@contextmanager
def fleet_router(endpoint: str) -> Iterator[FleetRouter]:
    """Start the router on ``endpoint``; stop it when the block ends."""
    router = FleetRouter(endpoint)
    try:
        yield router
    finally:
        router.close()
