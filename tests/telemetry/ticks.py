"""Synthetic ticks for the tests of the outputs alone (the publisher, the recorder).

The tick ``seq`` of a run on the thesis circle (r = 0.5 m, T = 9 s): the nominal pose plus
an error decaying as exp(-t). Not the controller: tests of the daemon's own ticks run the
real daemon (``tests.telemetry.live``).
"""

from __future__ import annotations

import math
import time

from qbotd.runtime.records import TickRecord

__all__ = ["make_tick"]

RADIUS_M = 0.5
PERIOD_S = 9.0


def make_tick(seq: int, *, dt_s: float = 0.01, mode: str = "running") -> TickRecord:
    """The tick ``seq`` of a run on the thesis circle, stamped now."""
    t = seq * dt_s
    w = 2 * math.pi / PERIOD_S
    nominal = (RADIUS_M * math.cos(w * t), RADIUS_M * math.sin(w * t), math.pi / 2 + w * t)
    decay = math.exp(-t)
    error = (-0.1 * decay, 0.02 * decay, 0.05 * decay)
    return TickRecord(
        seq=seq,
        t_s=t,
        stamp_s=time.monotonic(),
        pose=(nominal[0] + error[0], nominal[1] + error[1], nominal[2] + error[2]),
        nominal=nominal,
        error=error,
        u=(RADIUS_M * w, w),
        mode=mode,
        gains=(1.0, 0.0, 0.0, 0.0, 1.0, 1.2),
        pose_age_s=0.004,
        lateness_s=0.0002,
        compute_s=0.0003,
    )
