"""When an autostart tries again: a start refused for want of a fresh pose, within a window.

The service autostarts at the first tick whose fused pose is the motion capture's. The
start then checks the pose afresh (``qbotd.runtime.run_start``), and a machine stall just
as the first poses came can leave it stale there: seen beside a one-vCPU freezer
(deploy/SIMULATION.md). So a refusal that says "no valid pose" is tried again, at most
every ``RETRY_PERIOD_S`` (each try that is refused is a ``start_refused`` event), for
``[run] autostart_retry_s`` after the first; any other refusal (the start region, the
base's health) ends the autostart at once, as before.

Owner: the service's loop thread (``qbotd.runtime.service``), which alone calls ``attempt``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Final

from qbotd.control.start_gate import NO_VALID_POSE

__all__ = ["RETRY_PERIOD_S", "AutostartTries"]

logger = logging.getLogger(__name__)

RETRY_PERIOD_S: Final = 0.1
_NO_POSE: Final = f"refused: {NO_VALID_POSE}"


class AutostartTries:
    """Whether to try a start now, and what a refusal means. window_s: how long after the
    first try a "no valid pose" refusal is tried again (0: never); pending: whether an
    autostart was asked for at all."""

    def __init__(self, window_s: float, *, pending: bool = True) -> None:
        self.window_s = window_s
        self.pending = pending
        self.tries = 0
        self._first_s: float | None = None
        self._next_s = -float("inf")

    def attempt(self, now_s: float, start: Callable[[], str | None]) -> str | None:
        """At a tick with a motion-capture pose: try ``start`` if due. None while the
        autostart goes on (started, or to be tried again); the refusal that ends it."""
        if not self.pending or now_s < self._next_s:
            return None
        self.tries += 1
        if self._first_s is None:
            self._first_s = now_s
        refusal = start()
        if refusal is None:
            self.pending = False
            return None
        if refusal.startswith(_NO_POSE) and now_s - self._first_s < self.window_s:
            if self.tries == 1:  # once: the tries after it are start_refused events
                logger.warning("autostart %s; trying again for up to %g s", refusal,
                               self.window_s)  # fmt: skip
            self._next_s = now_s + RETRY_PERIOD_S
            return None
        self.pending = False
        return refusal
