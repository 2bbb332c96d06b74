"""The wait for the first valid pose at start-up: say why there is none, and give up in time.

Until the first valid pose, STATUS= (``systemctl status``) names why there is none (the
rigid body's id and what the mocap stream contains), refreshed at most once per
``POSE_WAIT_STATUS_PERIOD_S``. With a limit (``natnet.first_pose_timeout_s``, default 20 s,
below the unit's TimeoutStartSec=30s) the wait ends with that diagnosis as a start-up
failure: the unit fails with the reason, and Restart= retries, instead of sitting in
"activating" until systemd kills it without one. The NatNet client's own thread logs the
same diagnosis (rate-limited), so nothing is logged from the loop thread here.
"""

from __future__ import annotations

from typing import Final, Protocol

from qbotd.control.start_gate import untracked_reason

__all__ = ["POSE_WAIT_STATUS_PERIOD_S", "FirstPoseWait"]

POSE_WAIT_STATUS_PERIOD_S: Final = 1.0


class StatusSink(Protocol):
    """Where STATUS= lines go (the systemd notifier)."""

    def status(self, text: str) -> bool: ...


class FirstPoseWait:
    """Called by the loop thread on every tick without a valid pose (owned by it).

    limit_s: give up after this long (0: wait forever, only reporting why).
    """

    def __init__(self, notifier: StatusSink, limit_s: float) -> None:
        self._notifier = notifier
        self._limit_s = limit_s
        self._first_s: float | None = None
        self._next_status_s = 0.0
        self._status = ""

    def update(self, now_s: float, pose_source: object) -> str | None:
        """None while waiting; the failure (one line naming why) once the limit is reached."""
        if self._first_s is None:
            self._first_s = now_s
            self._next_status_s = now_s + POSE_WAIT_STATUS_PERIOD_S
        timed_out = self._limit_s > 0.0 and now_s - self._first_s >= self._limit_s
        if now_s < self._next_status_s and not timed_out:
            return None
        self._next_status_s = now_s + POSE_WAIT_STATUS_PERIOD_S
        reason = untracked_reason(pose_source)
        if timed_out:
            failure = f"no valid pose within {self._limit_s:g} s: {reason}"
            self._notifier.status(failure)
            return failure
        if reason != self._status:
            self._status = reason
            self._notifier.status(f"waiting for a valid pose: {reason}")
        return None
