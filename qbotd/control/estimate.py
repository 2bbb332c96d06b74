"""The pose the law acts on: measured, filtered, and predicted to when its command acts.

Per tick: the coasting estimator (qbotd.control.fusion) says whether the mocap is fresh; a new
frame goes through the filter (qbotd.control.pose_filter), whose estimate is true at the frame's
own stamp. With ``[control] latency_compensation`` it is then carried by the commands
already sent (qbotd.control.command_history) to now (``pose``: what the run is judged on) and on to
now + ``actuation_latency_s`` (``predicted``: what the law acts on, at trajectory time
t + that latency). Without it both are the estimate at its stamp, as a raw pose was.
A short gap in the mocap (a stall, a dropped frame: up to ``[filter] model_coast_s``
after the filter's last frame) is bridged by the same model; a longer one coasts on
odometry (qbotd.control.fusion) as before, carried forward the same way, and the filter restarts
on the next fresh frame. The safety checks keep judging ``fused``: the
measurement's age, never the prediction's.

The model believes the robot drives ``1 / v_correction`` times the forward speed sent
(and ``1 / omega_correction`` the turn rate): the correction is there because it does.
The loop thread is the only user (one owner, no lock).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from drivers.hal import DriveCommand, Odometry, Pose2D, PoseSample
from qbotd.config import Config
from qbotd.control.command_history import CommandHistory
from qbotd.control.controller import ControlParams
from qbotd.control.fusion import CoastingEstimator, FusedPose
from qbotd.control.pose_filter import PoseFilter

__all__ = ["Estimate", "PoseEstimator"]

NAN3 = (math.nan, math.nan, math.nan)
# How far back the model must reach beyond the oldest fresh pose and the latency, s.
_HISTORY_MARGIN_S = 0.5


class Estimate(NamedTuple):
    """One tick's poses (x_m, y_m, theta_rad; NaN when none).

    fused: the freshness verdict the safety layer judges; pose: the estimate now;
    measured: the raw mocap frame in use (NaN when not fresh); predicted: where the law
    acts; horizon_s: how far ahead of now ``predicted`` is (0 without compensation).
    Immutable (a tuple: built every tick, cheaper than a frozen dataclass).
    """

    fused: FusedPose
    pose: tuple[float, float, float]
    measured: tuple[float, float, float]
    predicted: tuple[float, float, float]
    horizon_s: float


class PoseEstimator:
    """Fresh-or-coasting, filter and predictor, with the ring of commands they share."""

    def __init__(self, config: Config) -> None:
        control = config.control
        self._latency_s = control.actuation_latency_s
        self._compensate = control.latency_compensation
        self._model_coast_s = config.filter.model_coast_s
        reach_s = config.safety.pose_fresh_s + self._latency_s + _HISTORY_MARGIN_S
        self.history = CommandHistory(int(reach_s * config.daemon.rate_hz) + 8)
        self.filter = PoseFilter(config.filter, self.history)
        self._coasting = CoastingEstimator(config.safety.pose_fresh_s)

    def reset(self) -> None:
        """Forget the anchor and the estimate (a new run, a new branch for the heading)."""
        self._coasting.reset()
        self.filter.reset()

    def sent(self, now_s: float, cmd: DriveCommand, params: ControlParams) -> None:
        """The command sent at ``now_s``, under the law's corrections ``params``."""
        self.history.append(
            now_s + self._latency_s,
            cmd.v_mps / params.v_correction,
            cmd.omega_radps / params.omega_correction,
        )

    def update(
        self, sample: PoseSample | None, odometry: Odometry | None, now_s: float
    ) -> Estimate:
        """This tick's estimate from the latest mocap sample and the base's odometry."""
        fused = self._coasting.update(sample, odometry, now_s)
        if fused.pose is None:
            return Estimate(fused, NAN3, NAN3, NAN3, 0.0)
        f = self.filter
        if fused.source == "mocap" and sample is not None:
            raw = fused.pose
            measured = (raw.x_m, raw.y_m, raw.theta_rad)
            if not f.valid or sample.stamp_s > f.stamp_s:
                f.update(raw.x_m, raw.y_m, raw.theta_rad, sample.stamp_s)
        elif self._compensate and f.valid and now_s - f.stamp_s <= self._model_coast_s:
            measured = NAN3  # a short gap (a stall, a dropped frame): the model carries on
        else:
            return self._coasting_estimate(fused, fused.pose, now_s)
        if not self._compensate:
            pose = (f.x_m, f.y_m, f.theta_rad)
            return Estimate(fused, pose, measured, pose, 0.0)
        pose = f.pose_at(now_s)
        if self._latency_s == 0.0:
            return Estimate(fused, pose, measured, pose, 0.0)
        predicted = f.pose_at(now_s + self._latency_s)
        return Estimate(fused, pose, measured, predicted, self._latency_s)

    def warm(self, now_s: float) -> tuple[float, float, float] | None:
        """What the law would act on at ``now_s`` from the current filter estimate, without
        changing anything (the loop's warm-up, qbotd.runtime.loop); None without one."""
        f = self.filter
        if not f.valid:
            return None
        pose = f.pose_at(now_s)  # both calls, as the tick makes them: the code is what warms
        return f.pose_at(now_s + self._latency_s) if self._compensate else pose

    def pose_at(
        self, t_s: float, otherwise: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """The estimate carried to monotonic ``t_s`` (with compensation and a filter
        estimate; else ``otherwise``)."""
        if self._compensate and self.filter.valid:
            return self.filter.pose_at(t_s)
        return otherwise

    def _coasting_estimate(self, fused: FusedPose, p: Pose2D, now_s: float) -> Estimate:
        """Coasting on odometry: the pose ``p`` is now's; the filter restarts on the next frame."""
        self.filter.reset()
        pose = (p.x_m, p.y_m, p.theta_rad)
        if not self._compensate:
            return Estimate(fused, pose, NAN3, pose, 0.0)
        predicted = self.history.move(*pose, now_s, now_s + self._latency_s)
        return Estimate(fused, pose, NAN3, predicted, self._latency_s)
