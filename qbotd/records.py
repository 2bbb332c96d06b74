"""Values the control loop hands to telemetry and recording (through bounded queues).

They are built once per tick on the loop thread and consumed on other threads; they are
frozen so no consumer can change what another sees.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Event", "TickRecord"]


@dataclass(frozen=True, slots=True)
class TickRecord:
    """One control tick.

    seq: tick counter since the daemon started (never resets within a process).
    t_s: trajectory time of the run (0 before a run starts).
    stamp_s: monotonic time of the tick.
    pose: measured (x_m, y_m, theta_rad) in the world frame, heading unwrapped.
    nominal: reference (x*, y*, theta*) at t_s.
    error: pose - nominal, (ex_m, ey_m, etheta_rad).
    u: command sent to the base after limits (v_mps, omega_radps).
    mode: the run mode ("idle", "running", "finished", "stopped", "fault", ...).
    gains: the 2x3 LQR gain applied, row-major (6 floats).
    pose_age_s: age of the pose used (NaN when none).
    lateness_s: how late the tick woke after its deadline.
    compute_s: how long the previous tick's work took.
    """

    seq: int
    t_s: float
    stamp_s: float
    pose: tuple[float, float, float]
    nominal: tuple[float, float, float]
    error: tuple[float, float, float]
    u: tuple[float, float]
    mode: str
    gains: tuple[float, float, float, float, float, float]
    pose_age_s: float
    lateness_s: float
    compute_s: float


@dataclass(frozen=True, slots=True)
class Event:
    """A mode change or safety event: ``kind`` is a short token, ``detail`` a sentence."""

    kind: str
    stamp_s: float
    detail: str
    t_s: float = 0.0
