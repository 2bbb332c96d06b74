"""The daemon's per-tick work: pose, safety, run lifecycle, control law, command, outputs.

:class:`Daemon` owns no threads and no clock: the fixed-rate loop calls :meth:`Daemon.tick`
with the loop's timing, and commands from other threads (zenoh queryables, signal
handlers, the CLI) are queued and applied at the start of the next tick, so the run
state is only ever touched by the loop thread. Telemetry and recording are outputs with
non-blocking ``record_tick``/``record_event`` methods that feed their own threads. The
pose is filtered and predicted to when the command acts (qbotd.control.estimate); the run's start
rules are qbotd.runtime.run_start's, the request queue's door qbotd.runtime.request_port's.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence

from drivers.hal import Base, DriveCommand, PoseSource
from gains import GainTable
from qbotd.calibration.online import online_estimator
from qbotd.config import Config
from qbotd.config.corrections import control_params
from qbotd.control.controller import control
from qbotd.control.estimate import PoseEstimator
from qbotd.control.frames import to_world
from qbotd.control.fusion import FusedPose
from qbotd.control.modes import ACTIVE_MODES, Mode
from qbotd.control.safety import active_run_reason, base_event_reason
from qbotd.control.separation import SeparationGuard
from qbotd.runtime.command_queue import CANCELLED_BY_STOP, Request, is_stale
from qbotd.runtime.records import Event, Output, TickRecord
from qbotd.runtime.request_port import RequestPort
from qbotd.runtime.run_start import MotionStart, start_verdict
from qbotd.runtime.start_at import TimedStart
from qbotd.runtime.summary import RunLog, RunSummary

__all__ = ["Daemon", "Output", "Request"]

logger = logging.getLogger(__name__)

_STOP = DriveCommand(0.0, 0.0)
_NO_GAINS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class Daemon(RequestPort):
    """The control daemon's state machine, driven one tick at a time.

    config: the deployment; table: the gain table loaded at start-up (table_name says
    where from); base, pose_source: the drivers; outputs: telemetry and recording.
    """

    def __init__(self, config: Config, table: GainTable, base: Base, pose_source: PoseSource,
                 *, table_name: str = "", outputs: Sequence[Output] = ()) -> None:  # fmt: skip
        super().__init__()
        self.config = config
        self.table = table
        self.table_name = table_name
        self.base = base
        self.pose_source = pose_source
        self.outputs = list(outputs)
        # the table's corrections ([[corrections]], else [run]); the online estimator
        # (None unless [online_calibration] enabled) adapts them during a run
        self.params = control_params(config.corrections, config.run, table, table_name)
        self._online = online_estimator(config)
        self.mode = Mode.IDLE
        self._mode_value: str = Mode.IDLE.value  # the mode's str, kept with it (read per tick)
        self.reason = ""
        self.seq = 0
        self.t_s = 0.0
        self.last_fused = FusedPose(None, math.nan, "none", math.inf)
        self.runs = 0
        self.summary: RunSummary | None = None
        self.on_run_end: Callable[[Daemon], None] | None = None
        self._estimator = PoseEstimator(config)
        self._motion = MotionStart(config.run)
        self.timed = TimedStart(config.run)  # timed starts, run and stop instants (wall clock)
        self._t0_s = 0.0
        self._overrun_fault = False
        self._halt = False  # after a fault: zero until the base's feedback shows it at rest
        self._log = RunLog(self._capacity(table))
        self._prime_heading()
        self._turn_rad = pose_source.frame_rotation_rad  # outputs in the world frame (frames)
        self.separation = SeparationGuard(config.safety, self._emit, self._turn_rad)

    @property
    def run_duration_s(self) -> float:
        """How long a run lasts: the table's horizon, or less if configured."""
        limit = self.config.run.max_duration_s
        return min(self.table.duration, limit) if limit > 0.0 else self.table.duration

    def _capacity(self, table: GainTable) -> int:
        timeout_s = self.config.run.motion_timeout_s
        return int((table.duration + timeout_s + 1.0) * self.config.daemon.rate_hz) + 16

    def _prime_heading(self) -> None:
        theta0 = float(self.table.nominal_at(0.0)[0][2])
        self.pose_source.set_reference_angle(theta0)
        self._estimator.reset()

    def overrun_streak(self, streak: int) -> None:
        """Loop callback: a streak of overruns is a fault (applied on the next tick)."""
        self._overrun_fault = True
        logger.error("%d consecutive loop overruns", streak)

    # -- the tick ----------------------------------------------------------------------

    def tick(self, now_s: float, lateness_s: float = 0.0, compute_s: float = 0.0) -> None:
        """One control period at monotonic time ``now_s``."""
        self.apply_requests(now_s)
        odometry = self.base.odometry()
        for event in self.base.events():
            self._emit(f"base_{event.kind}", event.detail, event.stamp_s)
            reason = base_event_reason(event, self.config.safety)
            if reason is not None and self.mode in ACTIVE_MODES:
                self._fault(reason, now_s)
        est = self._estimator.update(self.pose_source.latest(), odometry, now_s)
        fused = self.last_fused = est.fused
        self.separation.update(est.predicted, now_s)  # the other robots: seen, lost, near
        if self.mode in ACTIVE_MODES:
            self._check_safety(fused, now_s)
        if self.mode is Mode.STARTING:
            self._maybe_begin(odometry.left_m, odometry.right_m, now_s)
        finishing = False
        if self.mode is Mode.RUNNING:
            self.t_s = now_s - self._t0_s
            if self.t_s >= self.run_duration_s:
                self.t_s = self.run_duration_s
                finishing = True
        pose, t_s = est.pose, self.t_s
        if finishing:  # the estimate at the trajectory's end, not a late tick's overshoot
            pose = self._estimator.pose_at(self._t0_s + t_s, pose)
        if self.mode in ACTIVE_MODES and fused.pose is not None and not self.timed.pending:
            # the law at the moment its command acts: predicted pose, t + the same horizon
            out = control(est.predicted, t_s + est.horizon_s, self.table, self.params)
            cmd = _STOP if finishing else DriveCommand(out.v_mps, out.omega_radps)
            gains = out.gains  # the record's nominal and error are at t (the law's, if at t)
            nominal, error = (
                (out.nominal, out.error)
                if not (est.horizon_s or finishing)
                else self._error(pose, t_s)
            )
            self._log.append(t_s, pose, error)
        else:
            cmd = _STOP
            nominal, error = self._error(pose, t_s)
            gains = _NO_GAINS
        if finishing:
            self._end(Mode.FINISHED, f"completed {self.t_s:.2f} s of the trajectory", now_s)
        if self._halt:
            cmd = _STOP
            self._halt = not self.base.stopped()  # at once for a base that obeys at once
        self.base.command(cmd)
        self._estimator.sent(now_s, cmd, self.params)
        raw = est.measured
        if self._turn_rad:
            pose, nominal, error, raw = to_world(self._turn_rad, pose, nominal, error, raw)
        rec = TickRecord(
            seq=self.seq,
            t_s=self.t_s,
            stamp_s=now_s,
            pose=pose,
            nominal=nominal,
            error=error,
            u=(cmd.v_mps, cmd.omega_radps),
            mode=self._mode_value,
            gains=gains,
            pose_age_s=fused.age_s,
            lateness_s=lateness_s,
            compute_s=compute_s,
            pose_measured=raw,
        )
        for output in self.outputs:
            output.record_tick(rec)
        if self._online is not None:
            self.params = self._online.update(rec, self.params)
        self.seq += 1

    def warm(self, due_s: float) -> None:
        """The tick's own read-only path (estimate, law) just before the deadline ``due_s``
        ([daemon] warm_lead_s), results discarded: warm caches. Never the drivers: a
        simulated one's read may step its plant or draw its noise."""
        pose = self._estimator.warm(due_s)
        if pose is not None:
            t_s = min(max(0.0, due_s - self._t0_s), self.table.duration)
            control(pose, t_s, self.table, self.params)
            self._error(pose, t_s)

    def _error(
        self, pose: tuple[float, float, float], t_s: float
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        nominal = self.table.nominal_floats_at(min(t_s, self.table.duration))[0]
        return nominal, (pose[0] - nominal[0], pose[1] - nominal[1], pose[2] - nominal[2])

    def _check_safety(self, fused: FusedPose, now_s: float) -> None:
        reason = active_run_reason(self._overrun_fault, self.base.silence(), fused,
                                   self.separation, config=self.config, now_s=now_s)  # fmt: skip
        if reason is not None:
            self._fault(reason, now_s)

    def _maybe_begin(self, left_m: float, right_m: float, now_s: float) -> None:
        if self.timed.pending:  # trajectory time 0 at the instant, not at this tick
            t0_s = self.timed.due(now_s)
            verdict = None if t0_s is None else "begin"
        else:
            t0_s, verdict = now_s, self._motion.poll(left_m, right_m, now_s)
        if verdict == "begin" and t0_s is not None:
            why = f"base moving after {now_s - self._motion.start_s:.2f} s"
            self._t0_s, self.t_s = t0_s, now_s - t0_s
            self._set_mode(Mode.RUNNING, self.timed.begin(self.runs, t0_s, now_s, why), now_s)
        elif verdict is not None:
            self._fault(verdict, now_s)

    # -- requests, applied on the loop thread ------------------------------------------

    def _apply(self, request: Request, now_s: float) -> str | None:
        match request.verb:
            case "stop":
                self.timed.stopped(now_s)
                if self.mode in ACTIVE_MODES:
                    self._end(Mode.STOPPED, request.reason or "stopped by command", now_s)
                return None
            case "load":
                if self.mode in ACTIVE_MODES:
                    return f"cannot load a table while {self.mode.value}; stop first"
                self._load(request)
                return None
            case "start":
                if is_stale(request, self._requests.stop_generation()):
                    return CANCELLED_BY_STOP
                return self._start(request, now_s)
        return f"unknown request {request.verb!r}"

    def _load(self, request: Request) -> None:
        if request.table is not None:
            self.table = request.table
            self.table_name = request.table_name or ""
            self.params = control_params(
                self.config.corrections, self.config.run, self.table, self.table_name
            )
            self._log = RunLog(self._capacity(self.table))
            self._prime_heading()
            self.t_s = 0.0

    def _start(self, request: Request, now_s: float) -> str | None:
        if self.mode in ACTIVE_MODES:
            return f"already {self.mode.value}"
        if request.table is not None:
            self._load(request)
        self._prime_heading()
        fused = self._estimator.update(self.pose_source.latest(), self.base.odometry(), now_s).fused
        pose = None if fused.pose is None or fused.source != "mocap" else fused.pose
        reason, event = start_verdict(
            request, self.config, self.table, self.base, self.pose_source, pose=pose,
            timed=self.timed, now_s=now_s,
        )  # fmt: skip
        if reason is None:
            reason, event = self.separation.start_refusal(pose, self.table, now_s), True
        if reason is not None:
            if event:
                self._emit("start_refused", reason.removeprefix("refused: "), now_s)
            return reason
        odometry = self.base.odometry()
        self._motion.arm(odometry.left_m, odometry.right_m, now_s)
        self._overrun_fault = False
        self.t_s = 0.0
        self.summary = None
        self._log.clear()
        self.runs += 1
        self._set_mode(Mode.STARTING, f"run {self.runs} on {self.table_name or 'table'}", now_s)
        return None

    # -- transitions --------------------------------------------------------------------

    def _fault(self, reason: str, now_s: float) -> None:
        self.base.stop()
        self._halt = True
        self._end(Mode.FAULT, reason, now_s)

    def _end(self, mode: Mode, reason: str, now_s: float) -> None:
        self.base.stop()
        self.timed.cancel()
        self._set_mode(mode, reason, now_s)
        self.summary = self._log.summary(
            finished=mode is Mode.FINISHED, path_floor_m=self.config.run.path_floor_m
        )
        if self.on_run_end is not None:
            self.on_run_end(self)

    def _set_mode(self, mode: Mode, reason: str, now_s: float) -> None:
        self.mode = mode
        self._mode_value = mode.value
        self.reason = reason
        logger.info("mode %s: %s", mode.value, reason)
        self._emit(mode.value, reason, now_s)

    def _emit(self, kind: str, detail: str, stamp_s: float) -> None:
        event = Event(kind=kind, stamp_s=stamp_s, detail=detail, t_s=self.t_s)
        for output in self.outputs:
            output.record_event(event)
