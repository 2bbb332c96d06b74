"""A zenoh router in Python: ``qbotd router`` and the API behind it.

``open_router(listen, config_path)`` opens a zenoh session in router mode (eclipse-zenoh, no
separately built ``zenohd``) from a lab config of deploy/zenoh/ (authentication and access
control included), ``listen`` replacing the file's listen endpoints. ``RouterProcess`` runs
``python -m qbotd router`` as a child process and returns once it printed ``READY``: what the
fleet simulation and the tests use.

Without a config file the router is the embedded default's: listen on
``tcp/127.0.0.1:7447``, connect nowhere, no multicast or gossip scouting, no authentication.
"""

from __future__ import annotations

import json
import logging
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Final

import zenoh

from qbotd.telemetry.config import DEFAULT_ENDPOINT, ZenohSettings, make_zenoh_config
from qbotd.telemetry.diagnose import endpoints_of, open_session
from qbotd.telemetry.errors import EndpointInUseError, TelemetryError

__all__ = [
    "READY",
    "RouterError",
    "RouterProcess",
    "listen_endpoints",
    "log_sessions",
    "open_configured",
    "open_router",
    "router_config",
]

logger = logging.getLogger(__name__)

READY: Final = "READY"  # qbotd router's stdout line once listening: READY <endpoint> ...


class RouterError(TelemetryError):
    """The router process ended, or did not print READY in time, instead of listening."""


def router_config(listen: Sequence[str] | None, config_path: Path | None) -> zenoh.Config:
    """The router's zenoh Config: the file (or the embedded default) in mode "router".

    ``listen``: endpoints replacing the file's; None keeps them (the default listens on
    DEFAULT_ENDPOINT). Raises TelemetryConfigError for a missing or unreadable file or a bad
    endpoint, with the file or the endpoint named."""
    settings = ZenohSettings(listen=None if listen is None else tuple(listen),
                             config_path=config_path)  # fmt: skip
    config = make_zenoh_config(settings)
    mode = json.loads(config.get_json("mode"))
    if mode != "router":
        if config_path is not None:
            logger.warning("zenoh config file %s: mode %r replaced by 'router'", config_path, mode)
        config.insert_json5("mode", json.dumps("router"))
    return config


def listen_endpoints(config: zenoh.Config) -> list[str]:
    """The endpoints a router of this config listens on (what READY names)."""
    return endpoints_of(config, "listen") or [DEFAULT_ENDPOINT]


def open_router(listen: Sequence[str] | None = None, config_path: Path | None = None
                ) -> zenoh.Session:  # fmt: skip
    """A zenoh session in router mode, listening; close it to stop the router.

    Raises TelemetryConfigError (bad file or endpoint), EndpointInUseError (a listen address
    taken), TelemetryError (anything else zenoh refused), each on one line."""
    return open_configured(router_config(listen, config_path))


def open_configured(config: zenoh.Config) -> zenoh.Session:
    """open_router for a Config of router_config."""
    try:
        return open_session(config)
    except EndpointInUseError as exc:
        where = str(exc).split(": ", 1)[-1].split(" is already", 1)[0]
        raise EndpointInUseError(
            f"cannot open the router: {where} is already in use (is another router or qbotd "
            "listening there? choose another endpoint with --listen)"
        ) from None


def log_sessions(session: zenoh.Session) -> zenoh.TransportEventsListener[None]:
    """Log each session joining and leaving the router (keep the returned listener)."""

    def on_event(event: zenoh.TransportEvent) -> None:  # zenoh's thread; logging only
        transport = event.transport
        verb = "joined" if event.kind == zenoh.SampleKind.PUT else "left"
        logger.info("session %s %s (%s)", transport.zid, verb, transport.whatami)

    return session.info.declare_transport_events_listener(on_event)


def _read_ready(stdout: IO[str], deadline: float) -> str | None:
    """The endpoint of the child's READY line, or None if it ended or the deadline passed."""
    with selectors.DefaultSelector() as sel:
        sel.register(stdout, selectors.EVENT_READ)
        while (left := deadline - time.monotonic()) > 0:
            if not sel.select(left):
                return None
            line = stdout.readline()
            if not line:
                return None
            word, _, endpoint = line.strip().partition(" ")
            if word == READY:
                return endpoint
    return None


class RouterProcess:
    """``python -m qbotd router`` as a child process: ``with RouterProcess(ep) as r: ...``.

    ``start`` returns once the child printed READY (``endpoints``: what it listens on,
    ``endpoint`` the first) and raises RouterError with the child's last stderr line if it
    ended or did not get ready in ``ready_timeout_s``. ``close`` sends SIGTERM, waits
    ``stop_timeout_s``, then kills.
    ``env``: variables set for the child on top of this process's environment.
    Owner: the thread that made it (start and close are not for several threads)."""

    def __init__(self, listen: str | None = None, config_path: Path | None = None, *,
                 ready_timeout_s: float = 10.0, stop_timeout_s: float = 3.0,
                 env: Mapping[str, str] | None = None) -> None:  # fmt: skip
        self.argv = [sys.executable, "-m", "qbotd", "router"]
        if listen is not None:
            self.argv += ["--listen", listen]
        if config_path is not None:
            self.argv += ["--config", str(config_path)]
        self.env = None if env is None else {**os.environ, **env}
        self.ready_timeout_s = ready_timeout_s
        self.stop_timeout_s = stop_timeout_s
        self.endpoints: tuple[str, ...] = () if listen is None else (listen,)
        self.returncode: int | None = None
        self._proc: subprocess.Popen[str] | None = None
        # The child's stderr goes to a file, not a pipe nobody drains during a long run;
        # opened for appending, so our reads (seek, read) never move the child's writes.
        self._stderr: IO[str] | None = None
        self._stderr_kept = ""

    def start(self) -> RouterProcess:
        """Start the child and wait for its READY line."""
        self._stderr = tempfile.TemporaryFile("a+")  # noqa: SIM115 - closed in close()
        proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=self._stderr,
                                stdin=subprocess.DEVNULL, text=True, env=self.env)  # fmt: skip
        self._proc = proc
        assert proc.stdout is not None
        endpoint = _read_ready(proc.stdout, time.monotonic() + self.ready_timeout_s)
        if endpoint is None:
            self.close()
            why = self.stderr_text().strip().splitlines()
            detail = why[-1] if why else f"no READY within {self.ready_timeout_s:g} s"
            raise RouterError(f"qbotd router did not get ready: {detail}")
        self.endpoints = tuple(endpoint.split())
        return self

    @property
    def endpoint(self) -> str:
        """The first endpoint the router listens on ("" before it is ready)."""
        return self.endpoints[0] if self.endpoints else ""

    @property
    def pid(self) -> int | None:
        """The child's process id (None before start)."""
        return None if self._proc is None else self._proc.pid

    def stderr_text(self) -> str:
        """What the child wrote on stderr so far."""
        if self._stderr is None or self._stderr.closed:
            return self._stderr_kept
        self._stderr.flush()
        self._stderr.seek(0)
        return self._stderr.read()

    def close(self) -> int | None:
        """SIGTERM, a bounded wait, SIGKILL if needed; the child's exit status."""
        proc = self._proc
        if proc is None or self.returncode is not None:
            return self.returncode
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(self.stop_timeout_s)
            except subprocess.TimeoutExpired:
                logger.warning("qbotd router (pid %d) ignored SIGTERM; killed", proc.pid)
                proc.kill()
                proc.wait(self.stop_timeout_s)
        self.returncode = proc.returncode
        if proc.stdout is not None:
            proc.stdout.close()
        self._stderr_kept = self.stderr_text()
        if self._stderr is not None:
            self._stderr.close()
        return self.returncode

    def __enter__(self) -> RouterProcess:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.close()
