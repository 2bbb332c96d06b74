"""A token bucket for command admission: ``burst`` at once, then ``rate_hz`` a second.

Queries arrive on several zenoh threads at once; ``_lock`` guards the tokens, the last
refill time and the refusal count (all three are the bucket's alone).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from qbotd.telemetry.errors import TelemetryConfigError

__all__ = ["TokenBucket"]


class TokenBucket:
    """Admit at most ``burst`` commands at once and ``rate_hz`` a second on average.

    clock: monotonic seconds (``time.monotonic``; tests pass their own).
    """

    def __init__(
        self, rate_hz: float, burst: int, *, clock: Callable[[], float] = time.monotonic
    ) -> None:
        if not rate_hz > 0.0 or burst < 1:
            raise TelemetryConfigError(f"token bucket needs rate_hz > 0 and burst >= 1, "
                                       f"got {rate_hz!r}, {burst!r}")  # fmt: skip
        self.rate_hz = float(rate_hz)
        self.burst = int(burst)
        self._clock = clock
        self._lock = threading.Lock()
        self._tokens = float(burst)
        self._last_s = clock()
        self._refused = 0

    def take(self) -> bool:
        """One token if there is one (True), else count a refusal (False); never waits."""
        with self._lock:
            now_s = self._clock()
            tokens = self._tokens + (now_s - self._last_s) * self.rate_hz
            self._last_s = now_s
            if tokens >= 1.0:
                self._tokens = min(tokens, self.burst) - 1.0
                return True
            self._tokens = tokens
            self._refused += 1
            return False

    @property
    def refused(self) -> int:
        """How many ``take`` calls found the bucket empty."""
        return self._refused
