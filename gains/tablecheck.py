"""The physical bounds a gain table must respect, checked whenever one is loaded.

A table's seal (``gains.sealed``) is a checksum, not a signature: whoever can write the
file can re-seal it, so an intact file may still be absurd (a radius of 1e300 m, gains
multiplied by 1e300). :func:`check_metadata` and :func:`check_arrays` refuse such a table
with a TableError naming the field. The bounds, and why:

- reference parameters, by the unit their name carries: lengths ``*_m`` within
  ``MAX_EXTENT_M`` = 1 km of the origin (larger than any motion-capture volume), times
  ``*_s`` within ``MAX_HORIZON_S`` = one day (far beyond a battery charge), speeds
  ``*_mps`` within the Kobuki's rated 0.7 m/s, angles ``*_rad`` within 1000 rad;
- ``dt_s`` in [1e-4, 1] s: the daemon samples the table at its loop rate (at most 1 kHz),
  and a grid coarser than 1 s cannot follow gains that change as fast as a path turns;
- ``duration_s`` within a day and equal to the grid's last time, and at most
  ``MAX_SAMPLES`` = 2e6 grid points (about 500 MB of arrays; a day at 0.05 s is 1.7e6);
- ``limits``: wheel speed in (0, 0.7] m/s and wheel base in (0.1, 1) m, the daemon's
  own configuration bounds (``run.max_wheel_speed_mps``, ``run.wheel_base_m``);
- the reference drivable over the whole horizon within those limits, as ``build`` checked;
- every gain within ``MAX_GAIN`` = 1000 (per metre or per radian): a gain of 1000 1/s turns
  a 1 mm error, the size of motion-capture noise, into 1 m/s, more than the wheels can do;
- the gains, their slopes and P' equal to what R^-1 B' P gives from the stored P (they are
  derived from it when a table is built; if they disagree the arrays do not belong together).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gains.errors import TableError
from gains.reference import FloatArray, Reference, WheelLimits
from gains.riccati import derived_arrays
from gains.weights import Weights

__all__ = [
    "MAX_EXTENT_M",
    "MAX_GAIN",
    "MAX_HORIZON_S",
    "MAX_SAMPLES",
    "check_arrays",
    "check_metadata",
]

MAX_EXTENT_M = 1e3
MAX_HORIZON_S = 86_400.0
MAX_WHEEL_SPEED_MPS = 0.7
MAX_ANGLE_RAD = 1e3
MIN_DT_S, MAX_DT_S = 1e-4, 1.0
MAX_GAIN = 1e3
MAX_SAMPLES = 2_000_000
_WHEEL_BASE_M = (0.1, 1.0)
_AGREEMENT_RTOL = 1e-9

# unit suffix of a reference parameter -> (bound on |value|, unit, why)
_PARAM_BOUNDS = {
    "_m": (MAX_EXTENT_M, "m", "farther than any motion-capture volume"),
    "_s": (MAX_HORIZON_S, "s", "longer than a day"),
    "_mps": (MAX_WHEEL_SPEED_MPS, "m/s", "faster than the Kobuki drives"),
    "_rad": (MAX_ANGLE_RAD, "rad", "not an angle a path needs"),
}


def _number(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TableError(f"{field} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise TableError(f"{field} must be finite, got {value!r}")
    return float(value)


def _within(field: str, value: Any, low: float, high: float, why: str) -> float:
    number = _number(field, value)
    if not low <= number <= high:
        raise TableError(f"{field} = {number:g} is outside [{low:g}, {high:g}]: {why}")
    return number


def _check_params(params: Any) -> None:
    if not isinstance(params, dict):
        raise TableError(f"reference.params must be a table, got {params!r}")
    for key, value in params.items():
        field = f"reference.params.{key}"
        bound = next((b for suffix, b in _PARAM_BOUNDS.items() if key.endswith(suffix)), None)
        if bound is None:
            raise TableError(f"{field}: unknown parameter (no unit in its name)")
        limit, unit, why = bound
        values = value if isinstance(value, list) else [value]
        for i, item in enumerate(values):
            where = f"{field}[{i}]" if isinstance(value, list) else field
            number = _number(where, item)
            if abs(number) > limit:
                raise TableError(f"{where} = {number:g} {unit} is beyond ±{limit:g} {unit}: {why}")


def check_metadata(meta: dict[str, Any], end_s: float) -> WheelLimits:
    """Refuse metadata outside physical bounds; return the table's wheel limits.

    end_s: the last time of the grid (of the file, or the one about to be built).
    """
    reference = meta.get("reference")
    if not isinstance(reference, dict):
        raise TableError(f"reference must be a table, got {reference!r}")
    _check_params(reference.get("params"))
    dt_s = _within(
        "dt_s", meta.get("dt_s"), MIN_DT_S, MAX_DT_S, "not a loop period the daemon runs"
    )
    duration_s = _within(
        "duration_s", meta.get("duration_s"), 0.0, MAX_HORIZON_S, "longer than a day"
    )
    if abs(duration_s - end_s) > 1e-6 * max(1.0, duration_s):
        raise TableError(f"duration_s = {duration_s:g} disagrees with the grid's end {end_s:g}")
    if duration_s / dt_s > MAX_SAMPLES:
        raise TableError(
            f"duration_s / dt_s = {duration_s / dt_s:.3g} samples, more than {MAX_SAMPLES:.0e} "
            "(about 500 MB of arrays)"
        )
    limits = meta.get("limits")
    if not isinstance(limits, dict):
        raise TableError(f"limits must be a table, got {limits!r}")
    speed = _within(
        "limits.max_wheel_speed_mps",
        limits.get("max_wheel_speed_mps"),
        0.0,
        MAX_WHEEL_SPEED_MPS,
        "the Kobuki's rated wheel speed is 0.7 m/s",
    )
    if speed <= 0.0:
        raise TableError("limits.max_wheel_speed_mps must be > 0")
    low, high = _WHEEL_BASE_M
    base = _number("limits.wheel_base_m", limits.get("wheel_base_m"))
    if not low < base < high:
        raise TableError(
            f"limits.wheel_base_m = {base:g} is outside ({low:g}, {high:g}) m: "
            "not the axle of a small differential-drive base"
        )
    return WheelLimits(max_wheel_speed_mps=speed, wheel_base_m=base)


def _first_time(bad: np.ndarray, times: FloatArray) -> float:
    return float(times[int(np.argmax(bad.reshape(len(times), -1).any(axis=1)))])


def check_arrays(
    arrays: dict[str, FloatArray], reference: Reference, weights: Weights, limits: WheelLimits
) -> None:
    """Refuse a reference the robot cannot drive, absurd gains, or arrays that disagree."""
    times = arrays["times"]
    reference.check_drivable(float(times[-1]), limits)  # TrajectoryError: the caller wraps it
    gains = arrays["gains"]
    big = np.abs(gains) > MAX_GAIN
    if big.any():
        raise TableError(
            f"gains: |K| = {np.abs(gains).max():.3g} at t = {_first_time(big, times):.3f} s is "
            f"above {MAX_GAIN:g}: it would turn a 1 mm pose error into more than 1 m/s"
        )
    expected = dict(zip(("p_dot", "gains", "gains_dot"), derived_arrays(
        reference, weights, times, arrays["p"]), strict=True))  # fmt: skip
    for name, want in expected.items():
        got = arrays[name]
        tolerance = _AGREEMENT_RTOL * max(1.0, float(np.abs(want).max()))
        off = np.abs(got - want) > tolerance
        if off.any():
            raise TableError(
                f"{name}: differs from its value derived from p (R^-1 B' P) by up to "
                f"{np.abs(got - want).max():.3g} at t = {_first_time(off, times):.3f} s: "
                "the arrays do not belong together"
            )
