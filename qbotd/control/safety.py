"""Safety checks run on every tick of an active run; each returns why to stop, or None.

Bumper, cliff, wheel drop and over-current stop at once; a lost mocap pose is bridged by
odometry up to ``mocap_timeout_s``; a silent base (no feedback for ``feedback_timeout_s``)
or one that went offline is a fault; leaving the geofence stops.
"""

from __future__ import annotations

import math

from drivers.hal import BaseEvent, BaseEventKind, BaseHealth, Pose2D
from qbotd.config import Config, SafetySection
from qbotd.control.fusion import FusedPose
from qbotd.control.separation import SeparationGuard

__all__ = [
    "active_run_reason", "base_event_reason", "base_health_reason", "geofence_reason",
    "pose_reason",
]  # fmt: skip


def base_event_reason(event: BaseEvent, safety: SafetySection) -> str | None:
    """A base edge event that must stop the robot (by its kind, whichever the base)."""
    kind = event.kind
    stops = {
        BaseEventKind.BUMPER_PRESSED: safety.stop_on_bumper,
        BaseEventKind.CLIFF: safety.stop_on_cliff,
        BaseEventKind.WHEEL_DROP: safety.stop_on_wheel_drop,
        BaseEventKind.OVERCURRENT: safety.stop_on_overcurrent,
        BaseEventKind.OFFLINE: True,
    }
    if stops.get(kind, False):
        detail = f" ({event.detail})" if event.detail else ""
        return f"{_EVENT_TEXT.get(kind, kind.value.replace('_', ' '))}{detail}"
    return None


_EVENT_TEXT = {BaseEventKind.OFFLINE: "base offline"}


def base_health_reason(health: BaseHealth, safety: SafetySection) -> str | None:
    """The base link is down or silent.

    ``last_feedback_age_s`` is the base's silence as its driver heard it (a base that
    cannot go silent reports 0); a driver with a link goes offline at the same limit,
    passed from ``feedback_timeout_s`` by the factory (``DriverContext.silence_limit_s``).
    """
    age = health.last_feedback_age_s
    limit_ms = safety.feedback_timeout_s * 1000
    if age is not None and age > safety.feedback_timeout_s:
        return f"base feedback silent for {age * 1000:.0f} ms (limit {limit_ms:.0f} ms)"
    if age is None:
        return f"base feedback silent: no packet yet (limit {limit_ms:.0f} ms)"
    if not health.online:
        return f"base offline: {health.reason or 'no valid feedback'}"
    return None


def pose_reason(fused: FusedPose, safety: SafetySection) -> str | None:
    """No pose, or coasting on odometry for longer than allowed."""
    if fused.pose is None:
        return "no pose: mocap lost and nothing to coast from"
    if fused.source != "mocap" and fused.coasting_s > safety.mocap_timeout_s:
        return (
            f"mocap lost for {fused.coasting_s:.2f} s "
            f"(coasting limit {safety.mocap_timeout_s:.2f} s)"
        )
    return None


def geofence_reason(pose: Pose2D, safety: SafetySection) -> str | None:
    """Outside the configured rectangle."""
    x0, x1, y0, y1 = safety.geofence_m
    if not (math.isfinite(pose.x_m) and math.isfinite(pose.y_m)):
        return "pose is not finite"
    if not (x0 <= pose.x_m <= x1 and y0 <= pose.y_m <= y1):
        return (
            f"left the geofence at ({pose.x_m:.3f}, {pose.y_m:.3f}) m: "
            f"x in [{x0}, {x1}], y in [{y0}, {y1}]"
        )
    return None


def active_run_reason(
    overran: bool, silence: BaseHealth, fused: FusedPose, separation: SeparationGuard,
    *, config: Config, now_s: float,
) -> str | None:  # fmt: skip
    """Why an active run must stop this tick, the first of the checks in order, or None:
    a loop overrun streak, a silent base (every base: one that cannot go silent says so in
    its health), a lost pose, the geofence, another robot too close."""
    safety = config.safety
    if overran:
        return f"loop overran {config.daemon.overrun_streak} periods in a row"
    reason = base_health_reason(silence, safety) or pose_reason(fused, safety)
    if reason is None and fused.pose is not None:
        reason = geofence_reason(fused.pose, safety)
    return reason if reason is not None else separation.violation(now_s)
