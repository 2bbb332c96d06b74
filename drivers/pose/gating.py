"""Jump and speed gating: reject poses no robot could reach (marker swaps, mislabels)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.hal import Pose2D
from drivers.pose.projection import wrap_angle

__all__ = ["GateLimits", "PoseGate"]


@dataclass(frozen=True, slots=True)
class GateLimits:
    """How far a pose may move from the last accepted one in dt seconds.

    Position: tolerance_m + max_speed_mps * dt. Heading: tolerance_rad + max_turn_rate_radps
    * dt (no heading gate once that exceeds pi). reacquire_samples: this many consecutive
    rejected poses that agree with each other are taken as the truth (the robot really was
    moved, or the first accepted pose was the wrong one).
    """

    max_speed_mps: float = 1.5
    max_turn_rate_radps: float = 5.0 * math.pi
    tolerance_m: float = 0.05
    tolerance_rad: float = 0.35
    reacquire_samples: int = 12

    def __post_init__(self) -> None:
        values = (
            self.max_speed_mps,
            self.max_turn_rate_radps,
            self.tolerance_m,
            self.tolerance_rad,
        )
        if not all(math.isfinite(v) and v > 0.0 for v in values):
            raise ValueError("gate limits must be finite and > 0")
        if self.reacquire_samples < 1:
            raise ValueError("reacquire_samples must be >= 1")


class PoseGate:
    """Accepts or rejects wrapped ground poses against the last accepted one."""

    def __init__(self, limits: GateLimits | None = None) -> None:
        self.limits = limits or GateLimits()
        self.rejected = 0
        self.reacquired = 0
        self._last: tuple[Pose2D, float] | None = None
        self._candidate: tuple[Pose2D, float] | None = None
        self._candidate_count = 0

    def reset(self) -> None:
        """Forget the history: the next pose is accepted."""
        self._last = None
        self._candidate = None
        self._candidate_count = 0

    def _plausible(self, pose: Pose2D, t_s: float, ref: tuple[Pose2D, float]) -> bool:
        last, last_s = ref
        dt_s = abs(t_s - last_s)
        lim = self.limits
        distance_m = math.hypot(pose.x_m - last.x_m, pose.y_m - last.y_m)
        if distance_m > lim.tolerance_m + lim.max_speed_mps * dt_s:
            return False
        turn_limit = lim.tolerance_rad + lim.max_turn_rate_radps * dt_s
        return (
            turn_limit >= math.pi or abs(wrap_angle(pose.theta_rad - last.theta_rad)) <= turn_limit
        )

    def accept(self, pose: Pose2D, t_s: float) -> bool:
        """Whether ``pose`` (taken at ``t_s``) is plausible; accepted poses become the reference."""
        if self._last is None or self._plausible(pose, t_s, self._last):
            self._last = (pose, t_s)
            self._candidate, self._candidate_count = None, 0
            return True
        self.rejected += 1
        if self._candidate is not None and self._plausible(pose, t_s, self._candidate):
            self._candidate_count += 1
        else:
            self._candidate_count = 1
        self._candidate = (pose, t_s)
        if self._candidate_count >= self.limits.reacquire_samples:
            self.reacquired += 1
            self._last = (pose, t_s)
            self._candidate, self._candidate_count = None, 0
            return True
        return False
