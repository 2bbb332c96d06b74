"""Progress of a long table build: one line every few seconds of wall time.

A build of the thesis's case takes about 1 s and prints nothing; one of a long horizon
(10 minutes at dt 0.01: 2.5 s) or a slow reference reports how far the backward Riccati
integration has come, as the other long commands do (``fit-nn``, ``qbotd bench``). The
line goes to the stream the caller gives (``python -m gains build``: stderr), else to
this module's logger at INFO: only a command line writes to a terminal.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Final, TextIO

__all__ = ["PROGRESS_EVERY_S", "IntegrationProgress"]

PROGRESS_EVERY_S: Final = 2.0

logger = logging.getLogger(__name__)


class IntegrationProgress:
    """Called with the integration's time (s), going from ``horizon_s`` to 0; writes
    ``build: Riccati integrated from H s back to T s (P %), E s`` to ``stream`` (None: logs
    it) once ``every_s`` of wall time has passed since the start or the last line."""

    def __init__(
        self, horizon_s: float, *, every_s: float = PROGRESS_EVERY_S, stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:  # fmt: skip
        self._horizon_s = horizon_s
        self._every_s = every_s
        self._stream = stream
        self._clock = clock
        self._start_s = clock()
        self._next_s = self._start_s + every_s
        self.lines = 0

    def __call__(self, t_s: float) -> None:
        now_s = self._clock()
        if now_s < self._next_s:
            return
        self._next_s = now_s + self._every_s
        done = 100.0 * (self._horizon_s - t_s) / self._horizon_s if self._horizon_s > 0 else 100.0
        line = (
            f"build: Riccati integrated from {self._horizon_s:g} s back to {t_s:.1f} s "
            f"({done:.0f} %), {now_s - self._start_s:.1f} s"
        )
        if self._stream is None:
            logger.info("%s", line)
        else:
            self._stream.write(line + "\n")
            self._stream.flush()
        self.lines += 1
