"""Zenoh commands to daemon requests, off the zenoh threads and never in the way of a stop.

Threads and who owns what:
- zenoh threads only call :meth:`CommandBridge.accept`, which never blocks: a stop is
  announced to the daemon at once (every start that arrived before it is now stale) and
  handed to the stop thread; a start or load joins the bounded work queue.
- the stop thread (``qbotd-cmd-stop``) submits stops and nothing else, so a stop never waits
  behind a table load or a start. Stops are never refused and never rate limited, but
  coalesced: a stop arriving while another is waiting for the stop thread joins it (one
  request for the loop, every sender answered with its outcome); one arriving after the
  stop thread took the waiting one starts a new one, so every stop is applied after it
  arrived and a flood of stops costs the loop at most one request per tick.
- the work thread (``qbotd-cmd-work``) takes starts and loads in arrival order; tables are
  read through :class:`TableLoader` (regular files only, a bounded wait).
``_work``, ``_closed``, ``_pending_stop`` and ``stops_coalesced`` are guarded by ``_lock``;
``_stops`` is a thread-safe queue (one wake per new pending stop).
Every command is answered exactly once: done, refused, timed out, or cancelled.
"""

from __future__ import annotations

import collections
import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gains import GainTable
from qbotd.config import Config
from qbotd.control.table_load import TableLoader, TableLoadError
from qbotd.runtime.command_queue import CANCELLED_BY_STOP, CANCELLED_SHUTDOWN, TIMED_OUT
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.records import Event, TickRecord
from qbotd.telemetry import (
    Command,
    CommandReply,
    LoadCommand,
    StartCommand,
    Status,
    StopCommand,
    Telemetry,
    ZenohSettings,
)
from qbotd.telemetry.commands import Respond
from qbotd.telemetry.neighbours import watch_neighbours

__all__ = ["CommandBridge", "TelemetryOutput", "start_telemetry"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Work:
    command: StartCommand | LoadCommand
    respond: Respond
    deadline_s: float
    stop_generation: int


class CommandBridge:
    """Implements the telemetry AsyncCommandHandler for a Daemon.

    The limits come from ``[telemetry]``: command_timeout_s (how long a command may wait,
    from its arrival, before it is cancelled unapplied), command_queue (how many starts
    and loads may wait; more are refused at once) and stop_holdoff_s (starts arriving this
    soon after a stop are refused: they may have been sent before it, by a client that has
    since given up, and reach the daemon late behind a flood).
    """

    def __init__(self, daemon: Daemon, config: Config) -> None:
        self._daemon = daemon
        self._timeout_s = config.telemetry.command_timeout_s
        self._capacity = config.telemetry.command_queue
        self._loader = TableLoader(Path(config.base_dir), config.gains)
        self._lock = threading.Lock()
        self._work: collections.deque[_Work] = collections.deque()
        self._closed = False
        self._holdoff_s = config.telemetry.stop_holdoff_s
        self._last_stop_s = -math.inf  # arrival of the latest stop (monotonic); under _lock
        self._wake = threading.Condition(self._lock)
        self._stops: queue.SimpleQueue[bool] = queue.SimpleQueue()
        self._pending_stop: list[Respond] | None = None  # senders of the stop not yet taken
        self.stops_coalesced = 0
        self._threads = [
            threading.Thread(target=self._run_stops, name="qbotd-cmd-stop", daemon=True),
            threading.Thread(target=self._run_work, name="qbotd-cmd-work", daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    # -- zenoh threads -------------------------------------------------------------------

    def accept(self, command: Command, respond: Respond) -> None:
        """Queue one validated command; returns at once."""
        now_s = time.monotonic()
        if isinstance(command, StopCommand):
            self._daemon.note_stop()
            with self._lock:
                self._last_stop_s = now_s
                stale, self._work = list(self._work), collections.deque()
                pending, fresh = self._pending_stop, self._pending_stop is None
                if pending is None:
                    self._pending_stop = [respond]
                else:
                    pending.append(respond)
                    self.stops_coalesced += 1
            for item in stale:
                self._answer(item.respond, CANCELLED_BY_STOP)
            if fresh:
                self._stops.put(True)
            return
        with self._lock:
            since_stop_s = now_s - self._last_stop_s
            if self._closed:
                refusal: str | None = CANCELLED_SHUTDOWN
            elif isinstance(command, StartCommand) and since_stop_s < self._holdoff_s:
                refusal = (
                    f"refused: a stop came {since_stop_s:.2f} s ago; a start within "
                    f"stop_holdoff_s ({self._holdoff_s:g} s) of a stop may have been sent "
                    "before it; send it again"
                )
            elif len(self._work) >= self._capacity:
                refusal = f"busy: {self._capacity} commands already waiting; not applied"
            else:
                refusal = None
                deadline_s = now_s + self._timeout_s
                generation = self._daemon.stop_generation()
                self._work.append(_Work(command, respond, deadline_s, generation))
                self._wake.notify()
        if refusal is not None:
            self._answer(respond, refusal)

    # -- the bridge's threads ------------------------------------------------------------

    def _answer(
        self, respond: Respond, error: str | None, *, applied_wall_s: float | None = None
    ) -> None:
        mode = self._daemon.mode.value
        respond(
            CommandReply(ok=True, mode=mode, applied_wall_s=applied_wall_s)
            if error is None
            else CommandReply.refused(error, mode=mode)
        )

    def _run_stops(self) -> None:
        while self._stops.get():
            with self._lock:  # from here on, a new stop makes a new request
                senders, self._pending_stop = self._pending_stop or [], None
            error = self._daemon.submit(Request("stop"), timeout_s=self._timeout_s)
            # written by the loop thread before it finished the request (submit returned)
            applied_wall_s = self._daemon.timed.last_stop_wall_s
            for respond in senders:
                self._answer(respond, error, applied_wall_s=applied_wall_s)

    def _run_work(self) -> None:
        while True:
            with self._lock:
                while not self._work and not self._closed:
                    self._wake.wait()
                if self._closed:
                    return
                item = self._work.popleft()
            try:
                error = self._do(item)
            except Exception as exc:  # a bug here must not kill the command channel
                logger.exception("command %r failed", item.command)
                error = f"internal error: {type(exc).__name__}: {exc}"
            self._answer(item.respond, error)

    def _do(self, item: _Work) -> str | None:
        daemon = self._daemon
        if item.stop_generation < daemon.stop_generation():
            return CANCELLED_BY_STOP
        if time.monotonic() >= item.deadline_s:
            return TIMED_OUT
        spec = item.command.table
        table: GainTable | None = None
        if spec is not None:
            try:
                table = self._loader.load(spec, item.deadline_s - time.monotonic())
            except TableLoadError as exc:
                return f"refused: {exc}"
        remaining_s = item.deadline_s - time.monotonic()
        match item.command:
            case LoadCommand():
                request = Request("load", table=table, table_name=spec)
            case StartCommand(x0=x0, check_x0=check, at_wall_s=at_wall_s):
                request = Request(
                    "start",
                    table=table,
                    table_name=spec,
                    check_gate=check,
                    expected_x0=x0,
                    stop_generation=item.stop_generation,
                    start_at_wall_s=at_wall_s,
                )
        return daemon.submit(request, timeout_s=remaining_s)

    def close(self, timeout_s: float = 0.5) -> None:
        """Answer everything still waiting (cancelled), end the threads (bounded join)."""
        with self._lock:
            self._closed = True
            left, self._work = list(self._work), collections.deque()
            self._wake.notify_all()
        for item in left:
            self._answer(item.respond, CANCELLED_SHUTDOWN)
        self._stops.put(False)
        deadline = time.monotonic() + timeout_s
        for thread in self._threads:
            thread.join(max(0.0, deadline - time.monotonic()))


def start_telemetry(
    config: Config, daemon: Daemon, status: Callable[[], Status]
) -> tuple[Telemetry, CommandBridge]:
    """The daemon's zenoh face, up, and its command bridge; raises TelemetryError naming
    what failed (nothing is left running then)."""
    t = config.telemetry
    bridge = CommandBridge(daemon, config)
    try:
        # Precedence: an endpoint list set in [telemetry] wins; else the zenoh_config file's;
        # else the built-in default (listen on tcp/127.0.0.1:7447, connect nowhere).
        settings = ZenohSettings(
            listen=t.listen or None,
            connect=t.connect or None,
            config_path=config.resolve(t.zenoh_config) if t.zenoh_config else None,
        )
        telemetry = Telemetry(
            settings=settings,
            robot_id=config.daemon.robot_id,
            status_provider=status,
            command_handler=bridge,
            id_check_s=t.id_check_s,
            state_publish=t.state_publish,
            command_rate_hz=t.command_rate_hz,
            command_burst=t.command_burst,
        )
        telemetry.start()
        neighbours = watch_neighbours(telemetry, config)  # [safety] separation_m
        if neighbours is not None:  # set before the loop runs; read by the loop thread
            daemon.separation.source = neighbours
    except BaseException:
        bridge.close(timeout_s=0.2)
        raise
    return telemetry, bridge


class TelemetryOutput:
    """Adapts Telemetry's publish_* to the daemon's Output protocol (both never block)."""

    def __init__(self, telemetry: Telemetry) -> None:
        self._t = telemetry

    def record_tick(self, rec: TickRecord) -> None:
        """Queue the tick for zenoh."""
        self._t.publish_tick(rec)

    def record_event(self, ev: Event) -> None:
        """Queue the event for zenoh."""
        self._t.publish_event(ev)
