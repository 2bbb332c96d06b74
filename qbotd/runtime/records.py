"""Values the control loop hands to telemetry and recording (through bounded queues).

They are built once per tick on the loop thread and consumed on other threads; they are
frozen so no consumer can change what another sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

__all__ = ["Event", "Output", "TickRecord", "TickState"]

_NAN3 = (math.nan, math.nan, math.nan)


@dataclass(frozen=True, slots=True)
class TickState:
    """What every consumer of a tick sees: the fields of the ``qbot/<id>/state`` message.

    The telemetry's decoded ``StateSample`` is this; :class:`TickRecord` adds what the
    loop and the recording keep besides (gains, timing, the raw pose). Field meanings are
    :class:`TickRecord`'s.
    """

    seq: int
    t_s: float
    stamp_s: float
    pose: tuple[float, float, float]
    nominal: tuple[float, float, float]
    error: tuple[float, float, float]
    u: tuple[float, float]
    mode: str


@dataclass(frozen=True, slots=True)
class TickRecord(TickState):
    """One control tick.

    seq: tick counter since the daemon started (never resets within a process).
    t_s: trajectory time of the run (0 before a run starts).
    stamp_s: monotonic time of the tick.
    pose: the estimate of the pose now (x_m, y_m, theta_rad): the filtered mocap pose
    carried to the tick's time by the commands sent (qbotd.control.estimate); world frame,
    heading unwrapped; what the run is judged on.
    nominal: reference (x*, y*, theta*) at t_s.
    error: pose - nominal, (ex_m, ey_m, etheta_rad).
    u: command sent to the base after limits (v_mps, omega_radps).
    mode: the run mode ("idle", "running", "finished", "stopped", "fault", ...).
    gains: the 2x3 LQR gain applied, row-major (6 floats).
    pose_age_s: age of the measurement used, from its own stamp (NaN when none).
    lateness_s: how late the tick woke after its deadline.
    compute_s: how long the previous tick's work took.
    pose_measured: the raw mocap pose the tick received (NaN when none fresh).
    """

    gains: tuple[float, float, float, float, float, float]
    pose_age_s: float
    lateness_s: float
    compute_s: float
    pose_measured: tuple[float, float, float] = _NAN3


@dataclass(frozen=True, slots=True)
class Event:
    """A mode change or safety event: ``kind`` is a short token, ``detail`` a sentence."""

    kind: str
    stamp_s: float
    detail: str
    t_s: float = 0.0


class Output(Protocol):
    """Where ticks and events go (telemetry, recorder); both calls must never block."""

    def record_tick(self, rec: TickRecord) -> None: ...

    def record_event(self, ev: Event) -> None: ...
