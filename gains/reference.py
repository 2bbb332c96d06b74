"""Reference trajectories by differential flatness: from a planar path p(t) to x*(t), u*(t).

A reference gives the path position p(t) = (x*, y*) and its first two time derivatives;
everything else follows (gains/README.md, References):

    theta* = atan2(y*', x*')            (continuous: unwrapped along the path)
    v*     = |(x*', y*')|
    omega* = (x*' y*'' - y*' x*'') / v*^2

Subclasses implement :meth:`Reference.flat` (vectorised over time) and may override the
heading with a closed form. :meth:`Reference.check_drivable` rejects a path the robot
cannot drive forward within its wheel-speed limit, naming the time and the value.

Threads: a reference is shared by the control loop and the recorder. Its only mutable
state is the heading's branch grid, owned by the reference itself and published as one
immutable :class:`_BranchGrid` (read-only arrays, replaced whole by a single attribute
store, never changed in place), so a reader always sees times and headings of one grid.
A gain table covers its whole horizon when it is built or loaded
(:meth:`Reference.cover`), so the loop never grows the grid while it runs.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from gains.errors import TrajectoryError

__all__ = ["DEFAULT_LIMITS", "QBOT2_WHEEL_BASE_M", "Profile", "Reference", "WheelLimits"]

QBOT2_WHEEL_BASE_M = 0.235
FloatArray = NDArray[np.float64]

_BRANCH_GRID_STEP_S = 1e-3


@dataclass(frozen=True, slots=True)
class WheelLimits:
    """What the base can drive: wheel speed limit and the axle length that maps turn rate to it."""

    max_wheel_speed_mps: float = 0.7
    wheel_base_m: float = QBOT2_WHEEL_BASE_M


@dataclass(frozen=True, slots=True)
class Profile:
    """The nominal state and input sampled at times ``t_s`` (all arrays of one shape)."""

    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    theta_rad: FloatArray
    v_mps: FloatArray
    omega_radps: FloatArray


DEFAULT_LIMITS = WheelLimits()


@dataclass(frozen=True, slots=True)
class _BranchGrid:
    """A dense unwrapped heading over [0, end_s]: one value, so never seen half-updated."""

    end_s: float
    t_s: FloatArray
    theta_rad: FloatArray


_NO_GRID = _BranchGrid(-1.0, np.zeros(0), np.zeros(0))


class Reference(ABC):
    """A smooth, time-parameterised path the robot should follow (t >= 0)."""

    kind: ClassVar[str]

    def __init__(self) -> None:
        self._grid = _NO_GRID

    @abstractmethod
    def flat(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration of the path at ``t_s``, each of shape (n, 2)."""

    @abstractmethod
    def params(self) -> dict[str, Any]:
        """JSON-serialisable parameters that rebuild this reference (see ``trajectories``)."""

    def heading(self, t_s: FloatArray, velocity: FloatArray) -> FloatArray:
        """Continuous heading at ``t_s``: atan2 of the velocity put on the path's branch."""
        raw = np.arctan2(velocity[:, 1], velocity[:, 0])
        grid = self._branch_grid(float(np.max(t_s, initial=0.0)))
        estimate = np.interp(t_s, grid.t_s, grid.theta_rad)
        return np.asarray(raw + 2.0 * np.pi * np.round((estimate - raw) / (2.0 * np.pi)))

    def profile(self, t_s: FloatArray | float) -> Profile:
        """Sample x*, y*, theta*, v*, omega* at the given time(s)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        pos, vel, acc = self.flat(t)
        speed_sq = vel[:, 0] ** 2 + vel[:, 1] ** 2
        v = np.sqrt(speed_sq)
        with np.errstate(divide="ignore", invalid="ignore"):
            omega = (vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / speed_sq
        omega = np.where(speed_sq > 0.0, omega, 0.0)
        return Profile(t, pos[:, 0], pos[:, 1], self.heading(t, vel), v, omega)

    def state_input(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """Nominal state (x*, y*, theta*) and input (v*, omega*) at one time."""
        p = self.profile(t_s)
        return (
            np.array([p.x_m[0], p.y_m[0], p.theta_rad[0]]),
            np.array([p.v_mps[0], p.omega_radps[0]]),
        )

    def state_input_floats(
        self, t_s: float
    ) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """``state_input`` as plain floats (the control loop's form); references with a
        closed form override it to skip the arrays."""
        p = self.profile(t_s)
        return (
            (float(p.x_m[0]), float(p.y_m[0]), float(p.theta_rad[0])),
            (float(p.v_mps[0]), float(p.omega_radps[0])),
        )

    def heading_speed(self, t_s: float) -> tuple[float, float]:
        """theta*(t) and v*(t) at one time: all the Jacobians need."""
        p = self.profile(t_s)
        return float(p.theta_rad[0]), float(p.v_mps[0])

    def check_drivable(
        self, duration_s: float, limits: WheelLimits = DEFAULT_LIMITS, *, step_s: float = 1e-3
    ) -> None:
        """Raise TrajectoryError if the robot cannot drive this path over [0, duration_s]."""
        n = max(2, math.ceil(duration_s / step_s) + 1)
        p = self.profile(np.linspace(0.0, duration_s, n))
        for name, values in (("x", p.x_m), ("y", p.y_m), ("v", p.v_mps), ("omega", p.omega_radps)):
            bad = ~np.isfinite(values)
            if bad.any():
                i = int(np.argmax(bad))
                raise TrajectoryError(f"{self.kind}: {name} is not finite at t = {p.t_s[i]:.3f} s")
        slow = p.v_mps <= 1e-9
        if slow.any():
            i = int(np.argmax(slow))
            raise TrajectoryError(
                f"{self.kind}: forward speed must stay > 0, but v = {p.v_mps[i]:.6g} m/s "
                f"at t = {p.t_s[i]:.3f} s"
            )
        reversal = np.abs(np.diff(p.theta_rad)) > 0.5 * np.pi
        if reversal.any():
            i = int(np.argmax(reversal))
            i = i if p.v_mps[i] <= p.v_mps[i + 1] else i + 1
            raise TrajectoryError(
                f"{self.kind}: forward speed must stay > 0, but the path reverses "
                f"(v = {p.v_mps[i]:.3g} m/s) at t = {p.t_s[i]:.3f} s"
            )
        wheel = p.v_mps + 0.5 * limits.wheel_base_m * np.abs(p.omega_radps)
        fast = wheel > limits.max_wheel_speed_mps
        if fast.any():
            i = int(np.argmax(fast))
            raise TrajectoryError(
                f"{self.kind}: outer wheel needs {wheel[i]:.4f} m/s at t = {p.t_s[i]:.3f} s, "
                f"above the {limits.max_wheel_speed_mps} m/s limit"
            )

    def cover(self, horizon_s: float) -> None:
        """Precompute the heading's branch grid over [0, horizon_s] (a table's horizon)."""
        self._branch_grid(horizon_s)

    def _branch_grid(self, until_s: float) -> _BranchGrid:
        """A dense, unwrapped heading grid over at least [0, until_s], extended on demand.

        Two threads extending at once each build a whole grid and the last store wins;
        either grid is correct, and neither is ever modified after it is published.
        """
        grid = self._grid
        if until_s > grid.end_s:
            end_s = max(until_s, 2.0 * grid.end_s, 1.0)
            t = np.linspace(0.0, end_s, math.ceil(end_s / _BRANCH_GRID_STEP_S) + 1)
            _, vel, _ = self.flat(t)
            theta = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
            t.setflags(write=False)
            theta.setflags(write=False)
            grid = _BranchGrid(end_s, t, theta)
            self._grid = grid
        return grid
