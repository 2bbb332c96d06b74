"""The service lifecycle: drivers up, outputs up, real-time set-up, the loop, a clean stop.

Used by ``qbotd run`` (systemd starts it) and ``qbotd sim``. Systemd's notify protocol:
READY=1 after the drivers are up and the first valid tick, WATCHDOG=1 from the loop
itself (a stuck loop starves the watchdog), STATUS= on every mode change, STOPPING=1 on
the way out. SIGTERM or SIGINT stops the base, flushes and returns within a second.
Until the first valid pose STATUS= says why (bounded with mocap: ``qbotd.posewait``).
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
from qbotd.daemon import Daemon, Request
from qbotd.factory import Drivers, StartupError, make_drivers
from qbotd.loop import FixedRateLoop, TickTiming
from qbotd.loopstats import LoopStats, LoopStatsSnapshot
from qbotd.modes import ACTIVE_MODES, Mode
from qbotd.notify import Notifier
from qbotd.posewait import FirstPoseWait
from qbotd.records import Event, TickRecord
from qbotd.rt import apply_realtime, prepare_gc
from qbotd.runrecording import RunRecordings
from qbotd.status import StatusBoard
from qbotd.summary import RunSummary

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


class _EventLog:
    """Keeps the events of the process (bounded) for the summary's fault list."""

    def __init__(self) -> None:
        self.events: list[Event] = []

    def record_tick(self, rec: TickRecord) -> None:
        """Ticks are not kept."""

    def record_event(self, ev: Event) -> None:
        """Keep the first 1000 events."""
        if len(self.events) < 1000:
            self.events.append(ev)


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
        self._last_plant_s: float | None = None
        self._autostart_pending = self.autostart
        self._events = _EventLog()
        self._mode_seen = Mode.IDLE
        self._stop_reason = "stopped: the service is shutting down"
        limit_s = config.natnet.first_pose_timeout_s if config.pose_source == "natnet" else 0.0
        self._pose_wait = FirstPoseWait(self.notifier, limit_s)  # the loop thread's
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
        outputs: list[Any] = [self._events, *self.extra_outputs]
        recordings: RunRecordings | None = None
        telemetry: Any = None
        try:
            daemon = Daemon(
                cfg, self.table, self.drivers.base, self.drivers.pose, table_name=self.table_name
            )
            self.daemon = daemon
            self.board = StatusBoard(daemon, self.stats, self.drivers)
            if cfg.recording.enabled:
                recordings = RunRecordings(
                    directory=cfg.resolve(cfg.recording.directory),
                    nominal_path=lambda: nominal_path(daemon.table),
                    path=self.record_path,
                    viewer_url=cfg.recording.connect_viewer or None,
                    robot_id=cfg.daemon.robot_id,
                )
                outputs.append(recordings)
            if cfg.telemetry.enabled:
                telemetry = self._start_telemetry()
                outputs.append(_TelemetryOutput(telemetry))
            daemon.outputs = outputs
            self._run_loop(daemon)
        finally:
            self.notifier.stopping("stopping: base stopped")
            if self.daemon is not None and self.daemon.mode in ACTIVE_MODES:
                self.daemon.apply_now(Request("stop", reason=self._stop_reason), time.monotonic())
            self.drivers.close()
            if telemetry is not None:
                telemetry.close(drain_timeout_s=0.5)
            if recordings is not None:
                recordings.close()
            self.notifier.close()
        if self._pose_failure is not None:
            raise StartupError(self._pose_failure)
        d = self.daemon
        faults = [
            f"{e.kind}: {e.detail}" for e in self._events.events if e.kind == Mode.FAULT.value
        ]
        return ServiceResult(
            mode=d.mode.value if d else "idle",
            reason=d.reason if d else "",
            summary=d.summary if d else None,
            loop=self.stats.snapshot(),
            faults=faults,
            recordings=[str(p) for p in (recordings.paths if recordings else [])],
            events=list(self._events.events),
            refusal=self.refusal,
        )

    def _start_telemetry(self) -> Any:
        from qbotd.telemetry import Telemetry, TelemetryError, ZenohSettings
        from qbotd.telemetryglue import CommandBridge

        t = self.config.telemetry
        config_path = self.config.resolve(t.zenoh_config) if t.zenoh_config else None
        settings = ZenohSettings(
            listen=t.listen if t.listen or config_path is None else None,
            connect=t.connect if t.connect or config_path is None else None,
            config_path=config_path,
        )
        if self.board is None or self.daemon is None:
            raise RuntimeError("telemetry needs the daemon first")
        telemetry = Telemetry(
            settings=settings,
            robot_id=self.config.daemon.robot_id,
            status_provider=self.board.status,
            command_handler=CommandBridge(self.daemon, self.config),
        )
        try:
            telemetry.start()
        except TelemetryError as exc:
            raise StartupError(
                f"{exc} (is another qbotd listening there? choose another endpoint with "
                "[telemetry] listen or qbotd sim --zenoh-listen, or disable telemetry)"
            ) from exc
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

    def _tick(self, timing: TickTiming) -> bool:
        daemon, drivers = self.daemon, self.drivers
        if daemon is None or drivers is None:
            return False
        now = timing.woke_s
        plant = drivers.plant
        if plant is not None:
            if self._last_plant_s is not None:
                plant.step(now - self._last_plant_s)
            self._last_plant_s = now
        daemon.tick(now, timing.lateness_s, timing.compute_s)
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
        if self._autostart_pending and valid:
            self._autostart_pending = False
            refusal = daemon.apply_now(Request("start"), now)
            if refusal is not None:
                self.refusal = refusal
                logger.error("autostart %s", refusal)
                return not self.exit_after_run
        if daemon.mode is not self._mode_seen:
            self._mode_seen = daemon.mode
            self.notifier.status(f"{daemon.mode.value}: {daemon.reason}")
        if self.exit_after_run and daemon.runs > 0 and daemon.mode in _END_MODES:
            return False
        return not self._stop.is_set()


class _TelemetryOutput:
    """Adapts Telemetry's publish_* to the daemon's Output protocol."""

    def __init__(self, telemetry: Any) -> None:
        self._t = telemetry

    def record_tick(self, rec: TickRecord) -> None:
        """Queue the tick for zenoh."""
        self._t.publish_tick(rec)

    def record_event(self, ev: Event) -> None:
        """Queue the event for zenoh."""
        self._t.publish_event(ev)
