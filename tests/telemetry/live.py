"""The real daemon for the telemetry tests: ``qbotd run``'s Service on the in-process plant.

Nothing here stands in for the daemon: the drivers come from the daemon's own factory (the
default config's plant), the fixed-rate loop ticks the Daemon on a thread of its own, and
zenoh is the daemon's own face (``start_telemetry``: the TelemetryOutput and the
CommandBridge of ``qbotd.telemetry.glue``), listening on a free port of 127.0.0.1 in peer
mode with multicast scouting off (the daemon's defaults). Recording is off
(tests/recording covers it). Runs follow the real lifecycle: a start is answered once the
loop applied it (mode "starting") and the run is "running" once the plant moved, so a test
waits for a mode with :meth:`LiveDaemon.wait_mode`, whose wait is bounded.
"""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from qbotd.config import Config
from qbotd.control.table_source import open_table
from qbotd.runtime.daemon import Daemon
from qbotd.runtime.records import Event, TickRecord
from qbotd.runtime.service import Service, ServiceResult
from qbotd.telemetry import QbotClient, ZenohSettings

__all__ = ["TABLE", "EventTap", "LiveDaemon", "free_port", "live_config"]

TABLE = "builtin:circle_r0.5_T9"
START_TIMEOUT_S = 10.0


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def live_config(*, zenoh_config: Path | None = None, **changes: Any) -> Config:
    """The default config (plant drivers) with zenoh on a free loopback port, no recording.

    ``id_check_s`` is short (no other daemon shares these ports) and ``stop_holdoff_s`` is
    0 so tests sharing a daemon may start right after another's stop; the limits they
    relax are tested in test_command_limits and test_command_rate. ``changes`` are
    ``section__key`` values on top (``Config.replace``)."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    values: dict[str, Any] = {
        "telemetry__listen": (endpoint,),
        "telemetry__id_check_s": 0.05,
        "telemetry__stop_holdoff_s": 0.0,
        "recording__enabled": False,
    }
    if zenoh_config is not None:
        values["telemetry__zenoh_config"] = str(zenoh_config)
    values.update(changes)
    return Config().replace(**values)


@dataclass
class EventTap:
    """An Output of the daemon: keeps its events and counts its ticks.

    Owner: the loop thread appends and counts; tests only read (a list append and an int
    store are atomic under the GIL), and read the whole list only after a wait."""

    events: list[Event] = field(default_factory=list)
    ticks: int = 0
    last: TickRecord | None = None

    def record_tick(self, rec: TickRecord) -> None:
        """Count the tick and keep the newest."""
        self.ticks += 1
        self.last = rec

    def record_event(self, ev: Event) -> None:
        """Keep the event."""
        self.events.append(ev)

    def kinds(self) -> list[str]:
        """The kinds of the events so far."""
        return [e.kind for e in list(self.events)]


class LiveDaemon:
    """The Service on a thread: ``start`` returns once the loop ticks with zenoh up."""

    def __init__(self, config: Config, *, table: str = TABLE) -> None:
        self.config = config
        self.tap = EventTap()
        self.service = Service(
            config, open_table(table), table_name=table, install_signals=False,
            extra_outputs=[self.tap],
        )  # fmt: skip
        self.result: ServiceResult | None = None
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="live-daemon", daemon=True)

    @property
    def endpoint(self) -> str:
        """Where the daemon's zenoh session listens (connect clients here)."""
        endpoints = self.config.telemetry.listen or self.config.telemetry.connect
        return endpoints[0]

    @property
    def daemon(self) -> Daemon:
        """The running Daemon (read its values only: the loop thread owns them)."""
        daemon = self.service.daemon
        assert daemon is not None, "the service has not built its daemon"
        return daemon

    @property
    def mode(self) -> str:
        """The run mode now."""
        return self.daemon.mode.value

    def _run(self) -> None:
        try:
            self.result = self.service.run()
        except BaseException as exc:  # noqa: BLE001 - re-raised on the test's thread
            self.error = exc

    def start(self) -> LiveDaemon:
        """Start the service; return once it ticks (telemetry is up before the first tick)."""
        self._thread.start()
        if not self.wait_for(lambda: self.tap.ticks > 0 or not self._thread.is_alive(),
                             START_TIMEOUT_S):  # fmt: skip
            raise TimeoutError(f"the daemon did not tick within {START_TIMEOUT_S} s")
        if self.error is not None:
            raise self.error
        assert self._thread.is_alive(), "the service ended at start-up"
        return self

    def wait_for(self, predicate: Any, timeout_s: float = 5.0) -> bool:
        """Poll ``predicate`` every 5 ms until it holds or ``timeout_s`` passed."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.005)
        return bool(predicate())

    def wait_mode(self, *modes: str, timeout_s: float = 5.0) -> str:
        """The mode, once it is one of ``modes`` (AssertionError after ``timeout_s``)."""
        if not self.wait_for(lambda: self.mode in modes, timeout_s):
            raise AssertionError(f"mode {self.mode!r} after {timeout_s} s, wanted {modes}")
        return self.mode

    def client(self, timeout_s: float = 3.0) -> QbotClient:
        """A client session connected to the daemon (peer mode, loopback, no scouting)."""
        return QbotClient(settings=ZenohSettings(connect=(self.endpoint,)), timeout_s=timeout_s)

    def close(self) -> ServiceResult | None:
        """Stop the service (bounded) and return how it ended; raises what it raised."""
        self.service.request_stop()
        if self._thread.ident is not None:
            self._thread.join(5.0)
            assert not self._thread.is_alive(), "the service did not stop within 5 s"
        if self.error is not None:
            raise self.error
        return self.result

    def __enter__(self) -> LiveDaemon:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.close()
