"""Finite-horizon LQR along a reference: the matrix Riccati ODE integrated backwards.

Linearised error dynamics about the nominal (gains/README.md, The math; errata 2: A keeps v*):

    A(t) = [[0, 0, -v* sin theta*], [0, 0, v* cos theta*], [0, 0, 0]]
    B(t) = [[cos theta*, 0], [sin theta*, 0], [0, 1]]

    P' = P B R^-1 B' P - P A - A' P - Q,   P(Tf) = F            (errata 3: F, not R)
    K_lqr(t) = R^-1 B(t)' P(t)                                   (2x3)

The solution is returned on the grid t_k = k dt in increasing time, so index k holds the
solution at t_k (errata 1 of the source stored it reversed). Alongside P and K come their
exact time derivatives from the right-hand side, which make cubic Hermite interpolation
of the gain exact to the solver's accuracy between grid points.

Tolerances: DOP853 (8th order) at rtol 1e-10, atol 1e-12. P is O(1) for O(1) weights, and
the backward Riccati flow is contractive towards its periodic solution, so global error
stays near the local tolerance: ~1e-10 on the gains, four orders below the 1e-6 the
tables promise, and far below the gains' own sensitivity (tests check it against a
1e-13 solve by another method).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gains.errors import SolverError
from gains.reference import FloatArray, Reference
from gains.weights import Weights

__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_METHOD",
    "DEFAULT_RTOL",
    "RiccatiSolution",
    "dense_gain",
    "derived_arrays",
    "grid",
    "jacobians",
    "solve_riccati",
]

DEFAULT_METHOD = "DOP853"
DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12


def jacobians(theta_rad: float, v_mps: float) -> tuple[FloatArray, FloatArray]:
    """A(t) and B(t) of the unicycle linearised at heading theta*, speed v*."""
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    a = np.array([[0.0, 0.0, -v_mps * s], [0.0, 0.0, v_mps * c], [0.0, 0.0, 0.0]])
    b = np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])
    return a, b


@dataclass(frozen=True)
class RiccatiSolution:
    """The Riccati solution and LQR gain sampled on a uniform grid, with exact derivatives.

    times_s (N,), p (N, 3, 3), p_dot (N, 3, 3), gains (N, 2, 3), gains_dot (N, 2, 3).
    """

    times_s: FloatArray
    p: FloatArray
    p_dot: FloatArray
    gains: FloatArray
    gains_dot: FloatArray
    method: str
    rtol: float
    atol: float
    rhs_evaluations: int


def _riccati_rhs(
    p: FloatArray, theta_rad: float, v_mps: float, r_inv: FloatArray, q: FloatArray
) -> FloatArray:
    a, b = jacobians(theta_rad, v_mps)
    pb = p @ b
    pa = p @ a
    return np.asarray(pb @ r_inv @ pb.T - pa - pa.T - q)


def _integrate_backwards(
    reference: Reference,
    weights: Weights,
    duration_s: float,
    *,
    method: str,
    rtol: float,
    atol: float,
    t_eval: FloatArray | None = None,
    dense_output: bool = False,
    progress: Callable[[float], None] | None = None,
) -> tuple[Any, int]:
    """solve_ivp of the Riccati ODE from P(duration) = F to 0; the result and the RHS count.
    progress: called with the time (s) of each right-hand-side evaluation, going to 0."""
    r_inv: FloatArray = np.asarray(np.linalg.inv(weights.r), dtype=np.float64)
    q = np.asarray(weights.q)
    evaluations = 0

    def rhs(t_s: float, y: FloatArray) -> FloatArray:
        nonlocal evaluations
        evaluations += 1
        if progress is not None:
            progress(t_s)
        theta, v = reference.heading_speed(t_s)
        return _riccati_rhs(y.reshape(3, 3), theta, v, r_inv, q).ravel()

    from scipy.integrate import solve_ivp  # here: scipy costs ~0.4 s to import, and a
    # process that only loads tables (the daemon, every qbotctl) never solves

    sol = solve_ivp(
        rhs,
        (duration_s, 0.0),
        np.asarray(weights.f, dtype=np.float64).ravel(),
        method=method,
        t_eval=t_eval,
        dense_output=dense_output,
        rtol=rtol,
        atol=atol,
    )
    if sol.status != 0:
        raise SolverError(f"Riccati integration failed: {sol.message}")
    return sol, evaluations


def grid(duration_s: float, dt_s: float) -> FloatArray:
    """The table grid t_k = k dt over [0, duration]; duration must be a whole number of steps."""
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise SolverError(f"dt must be a finite number > 0, got {dt_s}")
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise SolverError(f"duration must be a finite number > 0, got {duration_s}")
    if dt_s > duration_s:
        raise SolverError(f"dt {dt_s} s is larger than the duration {duration_s} s")
    steps = duration_s / dt_s
    n = round(steps)
    if abs(steps - n) > 1e-6 * max(1.0, steps):
        raise SolverError(f"duration {duration_s} s is not a whole number of {dt_s} s steps")
    return np.arange(n + 1, dtype=np.float64) * dt_s


def solve_riccati(
    reference: Reference,
    weights: Weights,
    *,
    duration_s: float,
    dt_s: float,
    method: str = DEFAULT_METHOD,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    progress: Callable[[float], None] | None = None,
) -> RiccatiSolution:
    """Integrate the Riccati ODE from P(duration) = F back to 0 and sample it on the grid
    (progress: called with the integration's time, s, as it goes back to 0)."""
    times = grid(duration_s, dt_s)
    duration_s = float(times[-1])
    sol, evaluations = _integrate_backwards(
        reference, weights, duration_s, method=method, rtol=rtol, atol=atol,
        t_eval=times[::-1], progress=progress,
    )  # fmt: skip
    if sol.y.shape[1] != len(times):
        raise SolverError(f"Riccati integration failed: {sol.message}")
    p = sol.y.T[::-1].reshape(-1, 3, 3)
    p = 0.5 * (p + np.transpose(p, (0, 2, 1)))  # symmetric up to round-off; make it exact
    return _with_gains(
        reference=reference,
        weights=weights,
        times=times,
        p=p,
        method=method,
        rtol=rtol,
        atol=atol,
        evaluations=evaluations,
    )


def _with_gains(
    *,
    reference: Reference,
    weights: Weights,
    times: FloatArray,
    p: FloatArray,
    method: str,
    rtol: float,
    atol: float,
    evaluations: int,
) -> RiccatiSolution:
    p_dot, gains, gains_dot = derived_arrays(reference, weights, times, p)
    return RiccatiSolution(times, p, p_dot, gains, gains_dot, method, rtol, atol, evaluations)


def derived_arrays(
    reference: Reference, weights: Weights, times: FloatArray, p: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """P' (from the Riccati right-hand side), K = R^-1 B' P and K' on the grid, from P alone."""
    profile = reference.profile(times)
    c, s = np.cos(profile.theta_rad), np.sin(profile.theta_rad)
    n = len(times)
    a = np.zeros((n, 3, 3))
    a[:, 0, 2] = -profile.v_mps * s
    a[:, 1, 2] = profile.v_mps * c
    b = np.zeros((n, 3, 2))
    b[:, 0, 0], b[:, 1, 0], b[:, 2, 1] = c, s, 1.0
    b_dot = np.zeros((n, 3, 2))
    b_dot[:, 0, 0] = -s * profile.omega_radps
    b_dot[:, 1, 0] = c * profile.omega_radps
    r_inv: FloatArray = np.asarray(np.linalg.inv(weights.r), dtype=np.float64)
    bt = np.transpose(b, (0, 2, 1))
    pb = p @ b
    pa = p @ a
    p_dot = pb @ r_inv @ np.transpose(pb, (0, 2, 1)) - pa - np.transpose(pa, (0, 2, 1)) - weights.q
    gains = r_inv @ bt @ p
    gains_dot = r_inv @ (np.transpose(b_dot, (0, 2, 1)) @ p + bt @ p_dot)
    return p_dot, gains, gains_dot


def dense_gain(
    reference: Reference,
    weights: Weights,
    *,
    duration_s: float,
    method: str = DEFAULT_METHOD,
    rtol: float = 1e-13,
    atol: float = 1e-15,
) -> Callable[[FloatArray], FloatArray]:
    """An independent, tighter solve: K_lqr at arbitrary times from the solver's dense output.

    For verification only (slow); returns a function mapping times (M,) to gains (M, 2, 3).
    """
    sol, _ = _integrate_backwards(
        reference, weights, duration_s, method=method, rtol=rtol, atol=atol, dense_output=True
    )
    r_inv = np.linalg.inv(weights.r)
    if sol.sol is None:
        raise SolverError(f"Riccati integration failed: {sol.message}")
    dense = sol.sol

    def gain(t_s: FloatArray) -> FloatArray:
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        p = dense(t).T.reshape(-1, 3, 3)
        p = 0.5 * (p + np.transpose(p, (0, 2, 1)))
        theta = reference.profile(t).theta_rad
        b = np.zeros((len(t), 3, 2))
        b[:, 0, 0], b[:, 1, 0], b[:, 2, 1] = np.cos(theta), np.sin(theta), 1.0
        return np.asarray(r_inv @ np.transpose(b, (0, 2, 1)) @ p)

    return gain
