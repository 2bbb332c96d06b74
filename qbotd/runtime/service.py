"""The service lifecycle: drivers up, outputs up, real-time set-up, the loop, a clean stop.

Used by ``qbotd run`` (systemd starts it) and ``qbotd sim``. Systemd's notify protocol:
READY=1 after the drivers are up and the first valid tick, WATCHDOG=1 from the loop
itself (a stuck loop starves the watchdog), STATUS= on every mode change, STOPPING=1 on
the way out. SIGTERM or SIGINT stops the base, flushes and returns within a second.
Until the first valid pose STATUS= says why (bounded with mocap: ``qbotd.runtime.pose_wait``).
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from gains import GainTable
from qbotd.config import Config
from qbotd.control.modes import ACTIVE_MODES, Mode
from qbotd.recording.errors import RecordingError
from qbotd.recording.run import RunRecordings
from qbotd.recording.runmeta import run_metadata
from qbotd.runtime.autostart import AutostartTries
from qbotd.runtime.daemon import Daemon, Request
from qbotd.runtime.driver_factory import Drivers, StartupError, make_drivers
from qbotd.runtime.event_log import EventLog, forward_event
from qbotd.runtime.loop import FixedRateLoop, TickTiming
from qbotd.runtime.loop_stats import LoopStats, LoopStatsSnapshot
from qbotd.runtime.notify import Notifier
from qbotd.runtime.pose_wait import FirstPoseWait
from qbotd.runtime.records import Event
from qbotd.runtime.rt import apply_realtime, prepare_gc
from qbotd.runtime.run_timing import RunTiming, tick_lateness_s
from qbotd.runtime.status import StatusBoard
from qbotd.runtime.summary import RunSummary

__all__ = ["Service", "ServiceResult"]

logger = logging.getLogger(__name__)

_END_MODES = frozenset({Mode.FINISHED, Mode.STOPPED, Mode.FAULT})


@dataclass(frozen=True)
class ServiceResult:
    """How the service ended: last mode and reason, the last run's summary, loop stats."""

    mode: str
    reason: str
    summary: RunSummary | None
    loop: LoopStatsSnapshot
    faults: list[str]
    recordings: list[str]
    events: list[Event]
    refusal: str | None = None
    recording_errors: tuple[str, ...] = ()  # why runs were not (fully) recorded


def nominal_path(table: GainTable, points: int = 2000) -> np.ndarray:
    """The reference path (N x 2) over the table's horizon, for recordings."""
    profile = table.reference.profile(np.linspace(0.0, table.duration, points))
    return np.stack([profile.x_m, profile.y_m], axis=1)


class Service:
    """Runs the daemon on a fixed-rate loop until a signal, ``stop()``, or (with
    ``exit_after_run``) the end of the first run.

    config: the deployment; table, table_name: the gain table at start-up; record_path: a
    fixed .rrd path for the first run (else one file per run in recording.directory);
    exit_after_run: return when a run ends (``qbotd sim``); autostart: start a run as soon
    as the first valid pose arrives.
    """

    def __init__(
        self,
        config: Config,
        table: GainTable,
        *,
        table_name: str = "",
        record_path: Path | None = None,
        exit_after_run: bool = False,
        autostart: bool = False,
        install_signals: bool = True,
        extra_outputs: Sequence[Any] = (),
    ) -> None:
        self.config = config
        self.table = table
        self.table_name = table_name
        self.record_path = record_path
        self.exit_after_run = exit_after_run
        self.autostart = autostart or config.run.autostart
        self.install_signals = install_signals
        self.extra_outputs = list(extra_outputs)
        self.refusal: str | None = None
        self.notifier = Notifier.from_env()
        self.stats = LoopStats(config.daemon.rate_hz)
        self.loop: FixedRateLoop | None = None
        self.daemon: Daemon | None = None
        self.drivers: Drivers | None = None
        self.board: StatusBoard | None = None
        self._stop = threading.Event()
        self._ready_sent = False
        # the loop thread's
        self._autostart = AutostartTries(config.run.autostart_retry_s, pending=self.autostart)
        self._events = EventLog()
        self._run_timing = RunTiming()
        self._skipped_seen = 0
        self._mode_seen = Mode.IDLE
        self._stop_reason = "stopped: the service is shutting down"
        self._bridge: Any = None  # the zenoh command bridge, once telemetry is up
        self._pose_wait = FirstPoseWait(self.notifier, 0.0)  # the loop thread's; limit: run()
        self._pose_failure: str | None = None

    def request_stop(self) -> None:
        """Ask the service to stop (thread- and signal-safe)."""
        self._stop.set()
        if self.loop is not None:
            self.loop.request_stop()

    def run(self) -> ServiceResult:
        """Bring everything up, run the loop, tear down; raises StartupError on bad drivers."""
        cfg = self.config
        self.drivers = make_drivers(cfg)
        self._pose_wait = FirstPoseWait(self.notifier, self.drivers.pose.first_pose_timeout_s)
        outputs: list[Any] = [self._events, self._run_timing, *self.extra_outputs]
        recordings: RunRecordings | None = None
        telemetry: Any = None
        try:
            daemon = Daemon(
                cfg, self.table, self.drivers.base, self.drivers.pose, table_name=self.table_name
            )
            self.daemon = daemon
            daemon.on_run_end = self._on_run_end
            if cfg.recording.enabled:
                try:
                    recordings = RunRecordings(
                        directory=cfg.resolve(cfg.recording.directory),
                        nominal_path=lambda: nominal_path(daemon.table),
                        path=self.record_path,
                        viewer_url=cfg.recording.connect_viewer or None,
                        robot_id=cfg.daemon.robot_id,
                        report=lambda ev: forward_event(ev, outputs),
                        settings=cfg.recording,
                        # read on the manager thread at a run's start; the loop thread
                        # writes table_name only on a load, refused while a run is active
                        metadata=lambda: run_metadata(cfg, daemon.table_name),
                    )
                except RecordingError as exc:  # the live view's port taken
                    raise StartupError(str(exc)) from None
                outputs.append(recordings)
            self.board = StatusBoard(daemon, self.stats, self.drivers, recordings=recordings)
            if cfg.telemetry.enabled:
                from qbotd.telemetry.glue import TelemetryOutput

                telemetry = self._start_telemetry()
                # first: the state leaves as soon as the tick's record exists (its latency)
                outputs.insert(0, TelemetryOutput(telemetry))
            daemon.outputs = outputs
            self._run_loop(daemon)
        finally:
            self._shut_down(telemetry, recordings)
        if self._pose_failure is not None:
            raise StartupError(self._pose_failure)
        d = self.daemon
        runs = recordings.results if recordings is not None else []
        faults = [
            f"{e.kind}: {e.detail}" for e in self._events.events if e.kind == Mode.FAULT.value
        ]
        return ServiceResult(
            mode=d.mode.value if d else "idle",
            reason=d.reason if d else "",
            summary=d.summary if d else None,
            loop=self.stats.snapshot(),
            faults=faults,
            recordings=[str(r.path) for r in runs if r.path is not None],
            events=list(self._events.events),
            refusal=self.refusal,
            recording_errors=tuple(r.error for r in runs if r.error is not None),
        )

    def _shut_down(self, telemetry: Any, recordings: RunRecordings | None) -> None:
        """Base stopped first, then everything else, each step bounded: well under 1 s
        whatever is queued (commands waiting are answered "cancelled", not run)."""
        self.notifier.stopping("stopping: base stopped")
        daemon, drivers = self.daemon, self.drivers
        if daemon is not None:
            if daemon.mode in ACTIVE_MODES:
                daemon.apply_now(Request("stop", reason=self._stop_reason), time.monotonic())
            daemon.cancel_pending()
        if self._bridge is not None:
            self._bridge.close(timeout_s=0.2)
        if drivers is not None:
            drivers.close()
        if telemetry is not None:
            telemetry.close(drain_timeout_s=0.2)
        if recordings is not None:
            recordings.close()
        self.notifier.close()

    def _start_telemetry(self) -> Any:
        from qbotd.telemetry import TelemetryError
        from qbotd.telemetry.glue import start_telemetry

        if self.board is None or self.daemon is None:
            raise RuntimeError("telemetry needs the daemon first")
        try:
            telemetry, self._bridge = start_telemetry(self.config, self.daemon, self.board.status)
        except TelemetryError as exc:  # says what failed: endpoint, file, in use, id taken
            raise StartupError(str(exc)) from None
        return telemetry

    def _run_loop(self, daemon: Daemon) -> None:
        cfg = self.config.daemon
        loop = FixedRateLoop(
            cfg.rate_hz,
            self._tick,
            busy_wait_s=cfg.busy_wait_s,
            overrun_streak_fault=cfg.overrun_streak,
            on_overrun_streak=daemon.overrun_streak,
            stats=self.stats,
            warm=daemon.warm,
            warm_lead_s=cfg.warm_lead_s,
        )
        self.loop = loop
        if self._stop.is_set():
            return
        previous: dict[signal.Signals, Any] = {}
        if self.install_signals and threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGTERM, signal.SIGINT):
                previous[signum] = signal.signal(signum, self._on_signal)
        apply_realtime(
            fifo_priority=cfg.realtime_priority or None,
            cpus=cfg.cpu_affinity or None,
            lock_all_memory=cfg.lock_memory,
        )
        prepare_gc()
        try:
            loop.run()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        logger.info("%s: stopping", name)
        self._stop_reason = f"stopped by {name}"
        self.request_stop()

    def _on_run_end(self, daemon: Daemon) -> None:
        """Add the run's lateness to its summary (on the loop thread, as the run ends)."""
        if daemon.summary is not None:
            daemon.summary = self._run_timing.summarised(daemon.summary)

    def _tick(self, timing: TickTiming) -> bool:
        daemon, drivers = self.daemon, self.drivers
        if daemon is None or drivers is None:
            return False
        now = timing.woke_s
        # every output gets the lateness the loop statistics hold (qbotd.runtime.loop_stats)
        late_s = tick_lateness_s(
            timing.lateness_s, timing.skipped, self._skipped_seen, 1.0 / self.stats.rate_hz
        )
        self._skipped_seen = timing.skipped
        daemon.tick(now, late_s, timing.compute_s)
        valid = daemon.last_fused.pose is not None and daemon.last_fused.source == "mocap"
        if not self._ready_sent and not valid:
            self._pose_failure = self._pose_wait.update(now, drivers.pose)
            if self._pose_failure is not None:
                return False
        if not self._ready_sent and valid:
            self._ready_sent = True
            self.notifier.ready(f"ready: {daemon.mode.value}, table {self.table_name}")
        if self._ready_sent:
            self.notifier.kick(now)  # fed by the loop itself: a stuck loop starves it
        if self._autostart.pending and valid:
            refusal = self._autostart.attempt(now, lambda: daemon.apply_now(Request("start"), now))
            if refusal is not None:
                self.refusal = refusal
                logger.error("autostart %s (%d tries)", refusal, self._autostart.tries)
                return not self.exit_after_run
        if daemon.mode is not self._mode_seen:
            self._mode_seen = daemon.mode
            self.notifier.status(f"{daemon.mode.value}: {daemon.reason}")
        if self.exit_after_run and daemon.runs > 0 and daemon.mode in _END_MODES:
            return False
        return not self._stop.is_set()
