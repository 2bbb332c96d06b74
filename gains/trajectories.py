"""The path shapes: the thesis's circle, a figure-eight, a straight line, and waypoints.

Each is a :class:`gains.reference.Reference`; :func:`make_reference` rebuilds one from the
``kind`` and ``params`` stored in a gain-table file.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gains.errors import TrajectoryError
from gains.reference import FloatArray, Profile, Reference

__all__ = ["Circle", "FigureEight", "Line", "WaypointCurve", "load_waypoints", "make_reference"]


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise TrajectoryError(f"{name} must be a finite number > 0, got {value}")
    return float(value)


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise TrajectoryError(f"{name} must be finite, got {value}")
    return float(value)


class Circle(Reference):
    """The thesis's nominal circle (equations 14-17): counter-clockwise about the origin.

    x* = r cos(w t), y* = r sin(w t), theta* = pi/2 + w t, u* = (r w, w), w = 2 pi / T.
    """

    kind = "circle"

    def __init__(self, radius_m: float, period_s: float) -> None:
        super().__init__()
        self.radius_m = _positive("radius", radius_m)
        self.period_s = _positive("period", period_s)
        self.omega_radps = 2.0 * math.pi / self.period_s

    def flat(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration on the circle."""
        w, r = self.omega_radps, self.radius_m
        c, s = np.cos(w * t_s), np.sin(w * t_s)
        pos = np.stack([r * c, r * s], axis=1)
        vel = np.stack([-r * w * s, r * w * c], axis=1)
        return pos, vel, -(w * w) * pos

    def heading(self, t_s: FloatArray, velocity: FloatArray) -> FloatArray:
        """Closed form: pi/2 + w t."""
        return np.asarray(0.5 * math.pi + self.omega_radps * t_s)

    def state_input(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """Closed form of x*(t), u*(t)."""
        phase = self.omega_radps * t_s
        r = self.radius_m
        state = np.array([r * math.cos(phase), r * math.sin(phase), 0.5 * math.pi + phase])
        return state, np.array([r * self.omega_radps, self.omega_radps])

    def state_input_floats(
        self, t_s: float
    ) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """Closed form of x*(t), u*(t) as floats."""
        phase = self.omega_radps * t_s
        r = self.radius_m
        return (
            (r * math.cos(phase), r * math.sin(phase), 0.5 * math.pi + phase),
            (r * self.omega_radps, self.omega_radps),
        )

    def heading_speed(self, t_s: float) -> tuple[float, float]:
        """Closed form of theta*(t), v*."""
        return 0.5 * math.pi + self.omega_radps * t_s, self.radius_m * self.omega_radps

    def params(self) -> dict[str, Any]:
        """Radius and period."""
        return {"radius_m": self.radius_m, "period_s": self.period_s}


class FigureEight(Reference):
    """A lemniscate of Gerono centred on the origin: x = a sin(w t), y = (a/2) sin(2 w t).

    The speed never vanishes (x' and y' are never zero together), so it is drivable when
    slow enough; it starts at the origin heading +45 degrees.
    """

    kind = "figure8"

    def __init__(self, half_width_m: float, period_s: float) -> None:
        super().__init__()
        self.half_width_m = _positive("half width", half_width_m)
        self.period_s = _positive("period", period_s)
        self.omega_radps = 2.0 * math.pi / self.period_s

    def flat(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration on the figure-eight."""
        a, w = self.half_width_m, self.omega_radps
        s1, c1 = np.sin(w * t_s), np.cos(w * t_s)
        s2, c2 = np.sin(2 * w * t_s), np.cos(2 * w * t_s)
        pos = np.stack([a * s1, 0.5 * a * s2], axis=1)
        vel = np.stack([a * w * c1, a * w * c2], axis=1)
        acc = np.stack([-a * w * w * s1, -2.0 * a * w * w * s2], axis=1)
        return pos, vel, acc

    def params(self) -> dict[str, Any]:
        """Half width and period."""
        return {"half_width_m": self.half_width_m, "period_s": self.period_s}


class Line(Reference):
    """A straight line at constant speed from (x0, y0) along ``heading_rad``."""

    kind = "line"

    def __init__(
        self, speed_mps: float, *, heading_rad: float = 0.0, x0_m: float = 0.0, y0_m: float = 0.0
    ) -> None:
        super().__init__()
        self.speed_mps = _finite("speed", speed_mps)
        self.heading_rad = _finite("heading", heading_rad)
        self.x0_m = _finite("x0", x0_m)
        self.y0_m = _finite("y0", y0_m)

    def flat(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and (zero) acceleration on the line."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        d = self.speed_mps * t_s
        pos = np.stack([self.x0_m + c * d, self.y0_m + s * d], axis=1)
        vel = np.tile([self.speed_mps * c, self.speed_mps * s], (len(t_s), 1))
        return pos, vel, np.zeros_like(pos)

    def heading(self, t_s: FloatArray, velocity: FloatArray) -> FloatArray:
        """Constant heading, even at zero speed (so the degenerate line stays defined)."""
        return np.full_like(t_s, self.heading_rad)

    def profile(self, t_s: FloatArray | float) -> Profile:
        """As for any path, but with the signed speed: a negative one drives backwards."""
        p = super().profile(t_s)
        return replace(p, v_mps=np.full_like(p.t_s, self.speed_mps))

    def heading_speed(self, t_s: float) -> tuple[float, float]:
        """Closed form: constant heading and signed speed."""
        return self.heading_rad, self.speed_mps

    def params(self) -> dict[str, Any]:
        """Speed, heading and start point."""
        return {
            "speed_mps": self.speed_mps,
            "heading_rad": self.heading_rad,
            "x0_m": self.x0_m,
            "y0_m": self.y0_m,
        }


class WaypointCurve(Reference):
    """A C2 cubic spline through timed waypoints (t_s, x_m, y_m), natural at both ends."""

    kind = "waypoints"

    def __init__(self, t_s: FloatArray, x_m: FloatArray, y_m: FloatArray) -> None:
        super().__init__()
        t, x, y = (np.asarray(a, dtype=np.float64).ravel() for a in (t_s, x_m, y_m))
        if not len(t) == len(x) == len(y):
            raise TrajectoryError("waypoints: t, x and y must have the same length")
        if len(t) < 3:
            raise TrajectoryError(f"waypoints: need at least 3 waypoints, got {len(t)}")
        if not (np.isfinite(t).all() and np.isfinite(x).all() and np.isfinite(y).all()):
            raise TrajectoryError("waypoints: every value must be finite")
        if t[0] != 0.0:
            raise TrajectoryError(f"waypoints: the first waypoint must be at t = 0, not {t[0]}")
        steps = np.diff(t)
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0))
            raise TrajectoryError(
                f"waypoints: times must increase, but t = {t[i + 1]} follows {t[i]}"
            )
        self.t_s, self.x_m, self.y_m = t, x, y
        from scipy.interpolate import CubicSpline  # here: see gains.riccati

        self._spline = CubicSpline(t, np.stack([x, y], axis=1), bc_type="natural")
        self.end_s = float(t[-1])

    def flat(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Spline position, velocity and acceleration (extrapolated beyond the last waypoint)."""
        return self._spline(t_s), self._spline(t_s, 1), self._spline(t_s, 2)

    def check_drivable(self, duration_s: float, *args: Any, **kwargs: Any) -> None:
        """Also require the horizon to stay within the waypoints."""
        if duration_s > self.end_s + 1e-9:
            raise TrajectoryError(
                f"waypoints: duration {duration_s} s runs past the last waypoint at {self.end_s} s"
            )
        super().check_drivable(duration_s, *args, **kwargs)

    def params(self) -> dict[str, Any]:
        """The waypoints themselves."""
        return {"t_s": self.t_s.tolist(), "x_m": self.x_m.tolist(), "y_m": self.y_m.tolist()}


def load_waypoints(path: Path) -> WaypointCurve:
    """Read a CSV of ``t_s,x_m,y_m`` rows (a header row and ``#`` comments allowed)."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read waypoint file {path}: {exc}") from exc
    rows: list[tuple[float, float, float]] = []
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    for number, row in enumerate(csv.reader(lines), start=1):
        if number == 1 and row and not _is_number(row[0]):
            continue  # header
        if len(row) != 3:
            raise TrajectoryError(
                f"{path}: row {number} has {len(row)} fields, expected t_s,x_m,y_m"
            )
        try:
            rows.append((float(row[0]), float(row[1]), float(row[2])))
        except ValueError as exc:
            raise TrajectoryError(f"{path}: row {number}: {exc}") from exc
    if not rows:
        raise TrajectoryError(f"{path}: no waypoints")
    t, x, y = (np.array(col) for col in zip(*rows, strict=True))
    return WaypointCurve(t, x, y)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def make_reference(kind: str, params: dict[str, Any]) -> Reference:
    """Rebuild a reference from its kind and parameters (as stored in a table file)."""
    try:
        match kind:
            case "circle":
                return Circle(params["radius_m"], params["period_s"])
            case "figure8":
                return FigureEight(params["half_width_m"], params["period_s"])
            case "line":
                return Line(
                    params["speed_mps"],
                    heading_rad=params["heading_rad"],
                    x0_m=params["x0_m"],
                    y0_m=params["y0_m"],
                )
            case "waypoints":
                return WaypointCurve(
                    np.array(params["t_s"]), np.array(params["x_m"]), np.array(params["y_m"])
                )
    except (KeyError, TypeError) as exc:
        raise TrajectoryError(f"{kind}: bad parameters {params!r}: {exc}") from exc
    raise TrajectoryError(f"unknown trajectory kind {kind!r}")
