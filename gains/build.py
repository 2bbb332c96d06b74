"""From a reference and weights to a GainTable: drivability check, Riccati solve, provenance."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gains.reference import DEFAULT_LIMITS, Reference, WheelLimits
from gains.riccati import DEFAULT_ATOL, DEFAULT_METHOD, DEFAULT_RTOL, grid, solve_riccati
from gains.table import GainTable
from gains.tablecheck import check_metadata
from gains.weights import Weights

__all__ = ["build_table"]


def build_table(
    reference: Reference,
    weights: Weights | None = None,
    *,
    duration_s: float,
    dt_s: float,
    limits: WheelLimits = DEFAULT_LIMITS,
    method: str = DEFAULT_METHOD,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    command: str = "",
    progress: Callable[[float], None] | None = None,
) -> GainTable:
    """Check the reference is drivable over the horizon, solve the Riccati ODE, wrap the result.

    progress: called with the Riccati integration's time (s) as it goes from the horizon to 0.

    The metadata is held to the bounds every load checks (``gains.tablecheck``) before the
    solve, so a table that could not be loaded is never built.
    """
    weights = weights or Weights()
    meta: dict[str, Any] = {
        "reference": {"kind": reference.kind, "params": reference.params()},
        "weights": {"Q": weights.q.tolist(), "R": weights.r.tolist(), "F": weights.f.tolist()},
        "dt_s": dt_s,
        "duration_s": duration_s,
        "limits": {
            "max_wheel_speed_mps": limits.max_wheel_speed_mps,
            "wheel_base_m": limits.wheel_base_m,
        },
    }
    check_metadata(meta, duration_s)
    meta["duration_s"] = float(grid(duration_s, dt_s)[-1])
    reference.check_drivable(duration_s, limits)
    sol = solve_riccati(
        reference, weights, duration_s=duration_s, dt_s=dt_s, method=method, rtol=rtol,
        atol=atol, progress=progress,
    )  # fmt: skip
    meta |= {
        "solver": {
            "method": sol.method,
            "rtol": sol.rtol,
            "atol": sol.atol,
            "rhs_evaluations": sol.rhs_evaluations,
            "interpolation": "cubic Hermite on K with exact K' from the Riccati right-hand side",
        },
        "command": command,
    }
    return GainTable(
        times=sol.times_s,
        gains=sol.gains,
        gains_dot=sol.gains_dot,
        p=sol.p,
        p_dot=sol.p_dot,
        reference=reference,
        weights=weights,
        meta=meta,
    )
