"""The control law, pure: from (pose, trajectory time, table) to a wheel-limited command.

    u = C u*(t) - K_lqr(t) (x - x*(t)),     C = diag(v_correction, omega_correction)

C holds the thesis's input correction gains (Table 3: the nominal forward speed scaled
by 0.675 to 0.90 on the real robot); the default is 1. The command is then limited so
that neither wheel exceeds ``max_wheel_speed_mps``, scaling v and omega together so the
curvature (the path's shape) is kept. No I/O, no clock, no numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gains import GainTable

__all__ = ["ControlOutput", "ControlParams", "control", "limit_wheels"]


@dataclass(frozen=True, slots=True)
class ControlParams:
    """Input corrections and the wheel limit.

    v_correction, omega_correction: multiply the nominal inputs (thesis Table 3).
    max_wheel_speed_mps: each wheel's limit; wheel_base_m: the axle that maps omega to it.
    """

    v_correction: float = 1.0
    omega_correction: float = 1.0
    max_wheel_speed_mps: float = 0.7
    wheel_base_m: float = 0.235


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """The command after limits, and what produced it."""

    v_mps: float
    omega_radps: float
    nominal: tuple[float, float, float]
    error: tuple[float, float, float]
    saturated: bool
    gains: tuple[float, float, float, float, float, float]


def limit_wheels(
    v_mps: float, omega_radps: float, max_wheel_speed_mps: float, wheel_base_m: float
) -> tuple[float, float, bool]:
    """Scale (v, omega) down together so the faster wheel is at the limit; keeps curvature."""
    fastest = abs(v_mps) + 0.5 * wheel_base_m * abs(omega_radps)
    if fastest <= max_wheel_speed_mps:
        return v_mps, omega_radps, False
    scale = max_wheel_speed_mps / fastest
    return v_mps * scale, omega_radps * scale, True


def control(
    pose: tuple[float, float, float],
    t_s: float,
    table: GainTable,
    params: ControlParams,
) -> ControlOutput:
    """One evaluation of the law at trajectory time ``t_s`` (clamped into the table).

    Plain floats throughout (``GainTable.gains_at``, ``nominal_floats_at``): the same
    arithmetic as the array forms, at a fraction of their cost on the loop's cold cache."""
    t = min(max(t_s, 0.0), table.duration)
    x_nom, u_nom = table.nominal_floats_at(t)
    k = table.gains_at(t)
    ex = pose[0] - x_nom[0]
    ey = pose[1] - x_nom[1]
    eth = pose[2] - x_nom[2]
    v = params.v_correction * u_nom[0] - (k[0] * ex + k[1] * ey + k[2] * eth)
    omega = params.omega_correction * u_nom[1] - (k[3] * ex + k[4] * ey + k[5] * eth)
    if not (math.isfinite(v) and math.isfinite(omega)):
        v, omega = 0.0, 0.0
    v, omega, saturated = limit_wheels(v, omega, params.max_wheel_speed_mps, params.wheel_base_m)
    return ControlOutput(
        v_mps=v,
        omega_radps=omega,
        nominal=x_nom,
        error=(ex, ey, eth),
        saturated=saturated,
        gains=k,
    )
