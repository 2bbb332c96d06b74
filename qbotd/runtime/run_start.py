"""How a run starts: whether a start may go (base health, start gate, expected pose), and
when its trajectory time begins (at the command, when the base is seen moving, or at a
timed start's instant: qbotd.runtime.start_at).

Pure decisions on the loop thread's values; :class:`qbotd.runtime.daemon.Daemon` applies them.
"""

from __future__ import annotations

from drivers.hal import Base, Pose2D, PoseSource
from gains import GainTable
from qbotd.config import Config, RunSection
from qbotd.control.safety import base_health_reason
from qbotd.control.start_gate import (
    NO_VALID_POSE,
    start_mismatch,
    start_refusal,
    untracked_reason,
)
from qbotd.runtime.command_queue import Request
from qbotd.runtime.start_at import TimedStart

__all__ = ["MotionStart", "start_verdict"]


def start_verdict(
    request: Request,
    config: Config,
    table: GainTable,
    base: Base,
    pose_source: PoseSource,
    *,
    pose: Pose2D | None,
    timed: TimedStart | None = None,
    now_s: float = 0.0,
) -> tuple[str | None, bool]:
    """(refusal or None, whether the refusal is a ``start_refused`` event) for a start from
    ``pose`` (the fresh mocap pose, None when there is none). timed: the daemon's
    TimedStart, where a start with an instant that may go is armed at ``now_s`` (and
    refused if its instant is past or too far ahead)."""
    reason = base_health_reason(base.health(), config.safety)  # every base
    if reason is not None:
        return f"refused: {reason}", False
    xyt = None if pose is None else (pose.x_m, pose.y_m, pose.theta_rad)
    untracked = untracked_reason(pose_source) if xyt is None else ""
    if request.check_gate:
        reason = start_refusal(xyt, table, config.start_gate, untracked=untracked)
        if reason is not None:
            return f"refused: {reason}", True
    elif xyt is None:
        return f"refused: {NO_VALID_POSE}: {untracked}", False
    if request.expected_x0 is not None and xyt is not None:
        reason = start_mismatch(xyt, request.expected_x0, config.start_gate)
        if reason is not None:
            return f"refused: {reason}", True
    if request.start_at_wall_s is not None and timed is not None:
        return timed.arm(request.start_at_wall_s, now_s), False
    return None, False


class MotionStart:
    """A started run waits for the base to move (``run.start_on``); the loop thread owns it."""

    def __init__(self, run: RunSection) -> None:
        self._run = run
        self.start_s = 0.0
        self._wheels0 = (0.0, 0.0)

    def arm(self, left_m: float, right_m: float, now_s: float) -> None:
        """The start command was accepted at ``now_s`` with the wheels at these distances."""
        self._wheels0 = (left_m, right_m)
        self.start_s = now_s

    def poll(self, left_m: float, right_m: float, now_s: float) -> str | None:
        """Now: "begin" (trajectory time starts), a fault reason (a timeout), or None."""
        run = self._run
        travel_m = 0.5 * (abs(left_m - self._wheels0[0]) + abs(right_m - self._wheels0[1]))
        if run.start_on == "command" or travel_m >= run.motion_threshold_m:
            return "begin"
        if now_s - self.start_s > run.motion_timeout_s:
            return f"base did not move within {run.motion_timeout_s:.1f} s of the start"
        return None
