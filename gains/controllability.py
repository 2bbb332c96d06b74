"""Controllability of the linearised error dynamics along a reference, checked numerically.

The controllability Gramian over [t0, tf],

    W = int_{t0}^{tf} Phi(tf, t) B(t) B(t)' Phi(tf, t)' dt,

solves W' = A W + W A' + B B' with W(t0) = 0; the pair is controllable on the interval
iff W has full rank (3). (This is the reachability form; it has the same rank as the
form with Phi(t0, t), since Phi is invertible.) Rank is counted with a tolerance relative
to the largest singular value, as numpy's matrix_rank does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from gains.errors import SolverError
from gains.reference import FloatArray, Reference
from gains.riccati import jacobians

__all__ = ["GramianReport", "controllability_gramian"]


@dataclass(frozen=True)
class GramianReport:
    """The Gramian, its singular values (descending), its numerical rank and the verdict."""

    gramian: FloatArray
    singular_values: FloatArray
    rank: int
    t0_s: float
    tf_s: float

    @property
    def controllable(self) -> bool:
        """Full rank: every error direction can be driven to zero over the interval."""
        return self.rank == 3

    @property
    def smallest_singular_value(self) -> float:
        """The weakest direction's Gramian singular value."""
        return float(self.singular_values[-1])


def controllability_gramian(
    reference: Reference, t0_s: float, tf_s: float, *, rtol: float = 1e-10, atol: float = 1e-14
) -> GramianReport:
    """Integrate the Gramian of (A(t), B(t)) along ``reference`` over [t0_s, tf_s]."""
    if not (np.isfinite(t0_s) and np.isfinite(tf_s) and tf_s > t0_s):
        raise SolverError(f"need finite t0 < tf, got t0 = {t0_s}, tf = {tf_s}")

    def rhs(t_s: float, y: FloatArray) -> FloatArray:
        a, b = jacobians(*reference.heading_speed(t_s))
        w = y.reshape(3, 3)
        aw = a @ w
        return np.asarray(aw + aw.T + b @ b.T).ravel()

    sol = solve_ivp(rhs, (t0_s, tf_s), np.zeros(9), method="DOP853", rtol=rtol, atol=atol)
    if sol.status != 0:
        raise SolverError(f"Gramian integration failed: {sol.message}")
    w = sol.y[:, -1].reshape(3, 3)
    w = 0.5 * (w + w.T)
    sv = np.linalg.svd(w, compute_uv=False)
    tol = sv[0] * 3 * np.finfo(float).eps * 1e3
    return GramianReport(w, sv, int((sv > tol).sum()), t0_s, tf_s)
