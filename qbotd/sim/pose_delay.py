"""A pose source that measures late: each sample reaches the daemon ``delay_s`` after it was
taken, as a motion-capture system's does (qbotd compare gives the in-process plant the pose
latency a recorded run measured)."""

from __future__ import annotations

import collections
from collections.abc import Callable
from typing import Any

from drivers.hal import PoseSample

__all__ = ["DelayedPoseSource"]


class DelayedPoseSource:
    """``inner``'s samples, each handed out once it is ``delay_s`` old (the newest such; the
    first one at once, younger: the robot is at rest before a run). Owned by the loop
    thread (the only caller of ``latest``); the history is bounded by the delay over the
    call period, a few samples."""

    def __init__(self, inner: Any, delay_s: float, clock: Callable[[], float]) -> None:
        self.inner = inner
        self.delay_s = delay_s
        self._clock = clock
        self._pending: collections.deque[PoseSample] = collections.deque()
        self._last: PoseSample | None = None

    @property
    def frame_rotation_rad(self) -> float:
        """The inner source's."""
        return float(getattr(self.inner, "frame_rotation_rad", 0.0))

    def set_reference_angle(self, theta_rad: float) -> None:
        """Passed to the inner source."""
        setter = getattr(self.inner, "set_reference_angle", None)
        if setter is not None:
            setter(theta_rad)

    def latest(self) -> PoseSample | None:
        """The newest sample at least ``delay_s`` old."""
        sample = self.inner.latest()
        if sample is not None and (not self._pending or sample is not self._pending[-1]):
            self._pending.append(sample)
        due = self._clock() - self.delay_s + 1e-9
        while self._pending and self._pending[0].stamp_s <= due:
            self._last = self._pending.popleft()
        if self._last is None and self._pending:
            return self._pending[0]
        return self._last

    def close(self) -> None:
        """Nothing to close."""
