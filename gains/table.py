"""GainTable: the runtime view of a precomputed LQR gain schedule.

``gain_at(t)`` evaluates, on the interval holding t, the cubic Hermite interpolant of the
gain built from the grid values K(t_k) and their exact derivatives K'(t_k) (from the
Riccati right-hand side). Its error is O(dt^4 K''''), about 1e-11 at dt = 0.01 s for the
thesis's circles: the table is exact to the solver's accuracy at any t, not only on the
grid. The cubic's coefficients are precomputed per interval, so one call is a Horner
evaluation of six numbers with no allocation when ``out`` is given (any (2, 3) float
array: contiguous or not, a view or a transpose).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gains.reference import FloatArray, Reference
from gains.weights import Weights

__all__ = ["GainTable", "hermite_coefficients"]


def hermite_coefficients(values: FloatArray, slopes: FloatArray, dt_s: float) -> FloatArray:
    """Per-interval cubic coefficients (c0..c3 in s = (t - t_k)/dt) of shape (N-1, 4, M)."""
    y0, y1 = values[:-1], values[1:]
    m0, m1 = dt_s * slopes[:-1], dt_s * slopes[1:]
    return np.stack([y0, m0, 3.0 * (y1 - y0) - 2.0 * m0 - m1, 2.0 * (y0 - y1) + m0 + m1], axis=1)


class GainTable:
    """A gain schedule K_lqr(t) over [0, duration] with its reference and provenance.

    times (N,): grid seconds from 0; gains (N, 2, 3): K_lqr at those times; gains_dot: their
    time derivatives; p, p_dot (N, 3, 3): the Riccati solution; reference: the nominal
    trajectory; weights: Q, R, F; meta: the file's self-description (solver, tolerances).
    The arrays are read-only.
    """

    __slots__ = (
        "_coef",
        "_coef_rows",
        "_dt_s",
        "_duration_s",
        "_last",
        "gains",
        "gains_dot",
        "meta",
        "p",
        "p_dot",
        "reference",
        "times",
        "weights",
    )

    def __init__(
        self,
        *,
        times: FloatArray,
        gains: FloatArray,
        gains_dot: FloatArray,
        p: FloatArray,
        p_dot: FloatArray,
        reference: Reference,
        weights: Weights,
        meta: dict[str, Any],
    ) -> None:
        for array in (times, gains, gains_dot, p, p_dot):
            array.setflags(write=False)
        self.times, self.gains, self.gains_dot, self.p, self.p_dot = (
            times,
            gains,
            gains_dot,
            p,
            p_dot,
        )
        self.reference, self.weights, self.meta = reference, weights, meta
        n = len(times)
        self._dt_s = float(times[1] - times[0])
        self._duration_s = float(times[-1])
        coef = hermite_coefficients(gains.reshape(n, 6), gains_dot.reshape(n, 6), self._dt_s)
        self._coef = coef.reshape(n - 1, 4, 2, 3)
        # The same coefficients as Python floats, one flat row of 24 per interval (power-major:
        # c0 of the 6 gains, then c1, c2, c3): the loop's per-tick lookup touches no numpy.
        self._coef_rows: list[tuple[float, ...]] = [
            tuple(row) for row in coef.reshape(n - 1, 24).tolist()
        ]
        self._last = n - 2
        reference.cover(self.duration)

    @property
    def duration(self) -> float:
        """Horizon of the table in seconds."""
        return self._duration_s

    @property
    def dt_s(self) -> float:
        """Grid step in seconds."""
        return self._dt_s

    def gain_at(self, t: float, out: FloatArray | None = None) -> FloatArray:
        """K_lqr(t) as a (2, 3) array, any t in [0, duration]; writes into ``out`` if given."""
        if not 0.0 <= t <= self.times[-1]:
            raise ValueError(f"t = {t} s is outside the table's [0, {self.duration}] s")
        position = t / self._dt_s
        k = min(int(position), self._last)
        s = position - k
        c = self._coef[k]
        if out is None:
            out = np.empty((2, 3))
        elif out.shape != (2, 3):
            raise ValueError(f"out must have shape (2, 3), got {out.shape}")
        # In place on ``out`` itself (never on a reshape, which copies a strided view).
        np.multiply(c[3], s, out=out)
        out += c[2]
        out *= s
        out += c[1]
        out *= s
        out += c[0]
        return out

    def gains_at(self, t: float) -> tuple[float, float, float, float, float, float]:
        """K_lqr(t) as six floats (row-major: k11 k12 k13 k21 k22 k23), t in [0, duration].

        The same Hermite interpolation as ``gain_at`` in plain floats: what one control
        tick needs, without numpy's per-call overhead (large on a cold cache, after the
        loop has slept)."""
        if not 0.0 <= t <= self._duration_s:
            raise ValueError(f"t = {t} s is outside the table's [0, {self.duration}] s")
        position = t / self._dt_s
        k = min(int(position), self._last)
        s = position - k
        c = self._coef_rows[k]
        return (
            ((c[18] * s + c[12]) * s + c[6]) * s + c[0],
            ((c[19] * s + c[13]) * s + c[7]) * s + c[1],
            ((c[20] * s + c[14]) * s + c[8]) * s + c[2],
            ((c[21] * s + c[15]) * s + c[9]) * s + c[3],
            ((c[22] * s + c[16]) * s + c[10]) * s + c[4],
            ((c[23] * s + c[17]) * s + c[11]) * s + c[5],
        )

    def nominal_floats_at(
        self, t: float
    ) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """``nominal_at`` as plain floats: (x*, y*, theta*), (v*, omega*)."""
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t}")
        return self.reference.state_input_floats(t)

    def nominal_at(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Nominal state (x*, y*, theta*) (3,) and input (v*, omega*) (2,) at time t."""
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t}")
        return self.reference.state_input(t)

    def summary(self) -> dict[str, Any]:
        """Plain facts for printing: reference, horizon, grid, gain ranges, solver."""
        flat = self.gains.reshape(len(self.times), 6)
        return {
            "reference": {"kind": self.reference.kind, **self.reference.params()},
            "duration_s": self.duration,
            "dt_s": self.dt_s,
            "samples": len(self.times),
            "gain_at_0": self.gains[0].round(6).tolist(),
            "gain_min": flat.min(axis=0).round(6).tolist(),
            "gain_max": flat.max(axis=0).round(6).tolist(),
            "solver": self.meta.get("solver", {}),
        }
