"""The online speed estimator: adapts the forward-speed correction during a run.

Once per ``window_s`` of measured poses it compares how far the robot went forward
(the chord between the window's poses along their mean heading, made an arc by
``sinc(dtheta / 2)``, as ``qbotd calibrate`` does) with how far it was commanded to go
over the same window shifted back by the actuation latency. The ratio, averaged with
exponential forgetting over ``time_constant_s``, is the robot's speed scale ``s``; once
``min_travel_m`` has been commanded in the run the correction becomes ``1 / s``, kept
within ``max_change`` of the configured one (and within [run]'s (0, 2]). Each run starts
from the configured correction and the end of a run restores it.

Cost per tick: one append to a preallocated ring of (stamp, commanded travel) and a few
float operations (about 1 us back to back on the 2-core machine); the window's sums run
four times a second. The owner is the loop
thread (the daemon calls ``update`` from its tick, nothing else touches it).
"""

from __future__ import annotations

import dataclasses
import math

from qbotd.config import Config
from qbotd.config.corrections import OnlineCalibrationSection
from qbotd.control.controller import ControlParams
from qbotd.runtime.records import TickRecord

__all__ = ["OnlineSpeedEstimator", "online_estimator"]

_RUNNING = "running"


class OnlineSpeedEstimator:
    """settings: the [online_calibration] section; latency_s: [control]
    actuation_latency_s; rate_hz: the loop's rate (sizes the command history)."""

    def __init__(self, settings: OnlineCalibrationSection, latency_s: float, rate_hz: float):
        self._s = settings
        self._latency_s = latency_s
        self._forget = math.exp(-settings.window_s / settings.time_constant_s)
        size = int((latency_s + 2.0 * settings.window_s + 0.5) * rate_hz) + 8
        self._stamps = [0.0] * size  # the ring: tick stamps and commanded travel up to them
        self._travel = [0.0] * size
        self._size = size
        self._base: ControlParams | None = None
        self.scale = math.nan  # the current estimate (NaN until min_travel_m)
        self.last_run_scale = math.nan  # the estimate at the end of the last run
        self.updates = 0  # windows folded in this run
        self._reset()

    def _reset(self) -> None:
        self._n = 0
        self._head = -1
        self._last_stamp = math.nan
        self._last_v = 0.0
        self._total = 0.0
        self._anchor: tuple[float, float, float, float, float] | None = None
        self._sxy = self._sxx = self._commanded = 0.0
        self.scale = math.nan
        self.updates = 0

    def update(self, rec: TickRecord, params: ControlParams) -> ControlParams:
        """Fold in one tick; the parameters for the next tick."""
        if rec.mode != _RUNNING:
            if self._base is not None:
                params, self._base = self._base, None
                self.last_run_scale = self.scale
                self._reset()
            return params
        if self._base is None:
            self._base = params
        self._push(rec.stamp_s, rec.u[0])
        pose = getattr(rec, "pose_measured", rec.pose)
        stamp = rec.stamp_s - rec.pose_age_s
        if not (math.isfinite(pose[0]) and math.isfinite(pose[2]) and math.isfinite(stamp)):
            return params
        anchor = self._anchor
        if anchor is not None and stamp - anchor[0] < self._s.window_s:
            return params
        commanded = self._travel_at(stamp - self._latency_s)
        if not math.isfinite(commanded):
            return params
        self._anchor = (stamp, pose[0], pose[1], pose[2], commanded)
        if anchor is None:
            return params
        return self._fold(anchor, pose, commanded - anchor[4], params)

    def _fold(
        self,
        anchor: tuple[float, float, float, float, float],
        pose: tuple[float, float, float],
        commanded_m: float,
        params: ControlParams,
    ) -> ControlParams:
        dtheta = pose[2] - anchor[3]
        mid = 0.5 * (pose[2] + anchor[3])
        chord = (pose[0] - anchor[1]) * math.cos(mid) + (pose[1] - anchor[2]) * math.sin(mid)
        half = 0.5 * dtheta
        travel = chord / (math.sin(half) / half) if abs(half) > 1e-9 else chord
        f = self._forget
        self._sxy = f * self._sxy + commanded_m * travel
        self._sxx = f * self._sxx + commanded_m * commanded_m
        self._commanded += abs(commanded_m)
        self.updates += 1
        base = self._base
        if base is None or self._commanded < self._s.min_travel_m or self._sxx <= 0.0:
            return params
        self.scale = self._sxy / self._sxx
        if not self.scale > 0.0:
            return params
        limit = self._s.max_change
        low, high = base.v_correction * (1.0 - limit), base.v_correction * (1.0 + limit)
        v_corr = min(max(1.0 / self.scale, low), high, 2.0)
        return dataclasses.replace(params, v_correction=v_corr)

    def _push(self, stamp_s: float, v_mps: float) -> None:
        """Append a tick: the travel commanded up to its stamp (the last command held)."""
        if math.isfinite(self._last_stamp):
            self._total += self._last_v * (stamp_s - self._last_stamp)
        self._last_stamp, self._last_v = stamp_s, v_mps if math.isfinite(v_mps) else 0.0
        self._head = (self._head + 1) % self._size
        self._stamps[self._head] = stamp_s
        self._travel[self._head] = self._total
        self._n = min(self._n + 1, self._size)

    def _travel_at(self, t_s: float) -> float:
        """The commanded travel at ``t_s`` (NaN if before the history), interpolated."""
        if self._n == 0:
            return math.nan
        i = self._head
        if t_s >= self._stamps[i]:
            return self._total + self._last_v * (t_s - self._stamps[i])
        for _ in range(self._n - 1):
            j = (i - 1) % self._size
            t0, t1 = self._stamps[j], self._stamps[i]
            if t_s >= t0:
                w = (t_s - t0) / (t1 - t0) if t1 > t0 else 1.0
                return self._travel[j] + w * (self._travel[i] - self._travel[j])
            i = j
        return math.nan


def online_estimator(config: Config) -> OnlineSpeedEstimator | None:
    """The estimator ``config`` asks for ([online_calibration] enabled), else None."""
    section = config.online_calibration
    if not section.enabled:
        return None
    return OnlineSpeedEstimator(section, config.control.actuation_latency_s, config.daemon.rate_hz)
