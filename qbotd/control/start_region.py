"""The start-region file ``qbotd basin`` writes and the start gate reads.

A NumPy ``.npz`` (no pickles) holding the grid axes (``x_m``, ``y_m``, ``theta_rad``,
``theta_periodic``), the per-start results on that grid (``converged``, ``settle_time_s``,
``reversing_fraction``, ``saturated_fraction``, ``faulted``; shape (nx, ny, ntheta)), the
table it was measured for (``table`` as named, ``table_fingerprint``: a digest of its
reference, horizon and K(t)), the criterion the picture outlines (``criterion``, JSON), and
how it was measured (``setup``, JSON: period, corrections, plant). The gate applies the
config's own criterion to the results, so tightening it needs no new sweep.

A start between grid points is judged (``[start_gate] region_lookup``) by its nearest grid
point ("nearest", the default: the region is the measured points' cells, up to half a step
wider or narrower than the truth), or only admitted if **every** neighbouring grid point
is ("cell": the 2 x 2 x 2 corners of its cell, one point per axis on a grid line; never
larger than what was measured, but a start on the boundary, like the thesis's run 5 on
circle_r0.5_T9, is refused as soon as noise moves it off its grid point). A heading is
compared on the turn when the grid's headings cover one; a start outside the grid (beyond
half a step for "nearest") is refused.
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gains import GainTable

__all__ = [
    "Criterion", "FORMAT", "RegionError", "StartRegion", "cached_region", "load_region",
    "save_region", "table_fingerprint",
]  # fmt: skip

FORMAT = "qbotd-start-region-1"
_RESULTS = ("converged", "settle_time_s", "reversing_fraction", "saturated_fraction", "faulted")
_ON_LINE = 1e-6  # relative to the step: a coordinate this close to a grid line is on it
_TURN = 2.0 * math.pi


class RegionError(ValueError):
    """A start-region file that is missing, unreadable or not one."""


@dataclass(frozen=True)
class Criterion:
    """Who is admitted: converged, settled within ``max_settle_s``, reversing (v < 0) and
    at the wheel limit on at most the given fractions of the driven ticks."""

    max_settle_s: float
    max_reversing_fraction: float
    max_saturated_fraction: float

    def admitted(self, r: dict[str, np.ndarray]) -> np.ndarray:
        """Boolean array over the results ``r``."""
        with np.errstate(invalid="ignore"):
            return (
                r["converged"]
                & (r["settle_time_s"] <= self.max_settle_s)
                & (r["reversing_fraction"] <= self.max_reversing_fraction)
                & (r["saturated_fraction"] <= self.max_saturated_fraction)
            )

    def why_not(self, r: dict[str, np.ndarray], index: tuple[int, int, int]) -> str | None:
        """Why the grid point at ``index`` is not admitted (None: it is), naming the key."""
        if not r["converged"][index]:
            return "faults (geofence or no motion)" if r["faulted"][index] else "does not settle"
        settle, rev = float(r["settle_time_s"][index]), float(r["reversing_fraction"][index])
        sat = float(r["saturated_fraction"][index])
        if settle > self.max_settle_s:
            return f"settles in {settle:.2f} s (start_gate.max_settle_s = {self.max_settle_s:g})"
        if rev > self.max_reversing_fraction:
            return (
                f"reverses on {100 * rev:.1f} % of ticks "
                f"(start_gate.max_reversing_fraction = {self.max_reversing_fraction:g})"
            )
        if sat > self.max_saturated_fraction:
            return (
                f"is at the wheel limit on {100 * sat:.1f} % of ticks "
                f"(start_gate.max_saturated_fraction = {self.max_saturated_fraction:g})"
            )
        return None


def table_fingerprint(table: GainTable) -> str:
    """A digest of what the region depends on: the reference, the horizon, K(t)."""
    h = hashlib.sha256()
    ref = {"kind": table.reference.kind, **table.reference.params()}
    h.update(json.dumps([ref, table.duration, table.dt_s], sort_keys=True).encode())
    for t in np.linspace(0.0, table.duration, 33).tolist():
        h.update(np.asarray(table.gains_at(t)).tobytes())
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class StartRegion:
    """A loaded region: its axes, results, and what it was measured for."""

    path: str
    x_m: np.ndarray
    y_m: np.ndarray
    theta_rad: np.ndarray
    theta_periodic: bool
    results: dict[str, np.ndarray]
    table: str
    table_fingerprint: str
    criterion: Criterion
    setup: dict[str, Any]

    def neighbours(
        self, pose: tuple[float, float, float], *, nearest: bool = True
    ) -> list[tuple[int, int, int]] | None:
        """The grid points that judge ``pose`` (None: outside the grid): the nearest, or
        every corner of its cell."""
        ix = _neighbours(self.x_m, pose[0], nearest=nearest)
        iy = _neighbours(self.y_m, pose[1], nearest=nearest)
        it = _neighbours(
            self.theta_rad, pose[2], nearest=nearest, periodic=self.theta_periodic, angle=True
        )
        if ix is None or iy is None or it is None:
            return None
        return [(i, j, k) for i in ix for j in iy for k in it]

    def refusal(
        self, pose: tuple[float, float, float], criterion: Criterion, *, nearest: bool = True
    ) -> str | None:
        """Why a start at ``pose`` is not admitted under ``criterion`` (None: it is)."""
        x, y, theta = pose
        where = f"start ({x:.3f}, {y:.3f}, {theta:.3f})"
        points = self.neighbours(pose, nearest=nearest)
        if points is None:
            th = self.theta_rad
            return (
                f"{where} is outside the measured start region's grid ({Path(self.path).name}: "
                f"x {self.x_m[0]:.2f}..{self.x_m[-1]:.2f} m, y {self.y_m[0]:.2f}.."
                f"{self.y_m[-1]:.2f} m, theta {th[0]:.3f}..{th[-1]:.3f} rad)"
            )
        for index in points:
            reason = criterion.why_not(self.results, index)
            if reason is not None:
                i, j, k = index
                return (
                    f"{where} is outside the measured start region ({Path(self.path).name}): "
                    f"from grid point ({self.x_m[i]:.3f}, {self.y_m[j]:.3f}, "
                    f"{self.theta_rad[k]:.3f}) the run {reason}"
                )
        return None


def _neighbours(
    axis: np.ndarray,
    q: float,
    *,
    nearest: bool,
    periodic: bool = False,
    angle: bool = False,
) -> list[int] | None:
    """Indices of the grid points of ``axis`` that judge ``q``: the nearest (within half a
    step), or the one it is on, else the two that bracket it (None: outside). A heading is
    compared on the turn (``periodic``) or put on the branch nearest the axis (``angle``)."""
    step = float(axis[1] - axis[0]) if len(axis) > 1 else 1.0
    if periodic:
        d = np.abs(np.remainder(q - axis + 0.5 * _TURN, _TURN) - 0.5 * _TURN)
    else:
        if angle:
            centre = 0.5 * float(axis[0] + axis[-1])
            q += _TURN * round((centre - q) / _TURN)
        d = np.abs(q - axis)
    if nearest:
        i = int(np.argmin(d))
        return [i] if periodic or d[i] <= 0.5 * step * (1.0 + _ON_LINE) else None
    on_line = np.flatnonzero(d <= step * _ON_LINE)
    if len(on_line):
        return [int(on_line[0])]
    near = np.flatnonzero(d < step * (1.0 - _ON_LINE))
    return [int(i) for i in near] if len(near) == 2 else None


def save_region(
    path: Path | str,
    *,
    axes: tuple[np.ndarray, np.ndarray, np.ndarray],
    theta_periodic: bool,
    results: dict[str, np.ndarray],
    table: str,
    fingerprint: str,
    criterion: Criterion,
    setup: dict[str, Any],
) -> None:
    """Write a region file (``path`` as given: a ``.npz`` name is best)."""
    arrays: dict[str, Any] = {name: np.asarray(results[name]) for name in _RESULTS}
    with open(path, "wb") as f:
        np.savez_compressed(
            f,
            format=np.array(FORMAT),
            x_m=axes[0],
            y_m=axes[1],
            theta_rad=axes[2],
            theta_periodic=np.array(theta_periodic),
            table=np.array(table),
            table_fingerprint=np.array(fingerprint),
            criterion=np.array(json.dumps(criterion.__dict__)),
            setup=np.array(json.dumps(setup)),
            **arrays,
        )


def load_region(path: Path | str) -> StartRegion:
    """Read and check a region file (RegionError with the reason, one line) and cache it."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            items = {name: data[name] for name in data.files}
    except FileNotFoundError:
        raise RegionError(f"no such file {path}; make one with `qbotd basin`") from None
    except (OSError, ValueError, EOFError) as exc:
        raise RegionError(f"{path} is not a start-region file ({exc})") from None
    if str(items.get("format", "")) != FORMAT:
        raise RegionError(f"{path} is not a start-region file (format is not {FORMAT})")
    try:
        x, y, th = (np.asarray(items[k], dtype=np.float64) for k in ("x_m", "y_m", "theta_rad"))
        results = {name: np.asarray(items[name]) for name in _RESULTS}
        shape = (len(x), len(y), len(th))
        if any(a.shape != shape for a in results.values()) or min(shape) < 1:
            raise RegionError(f"{path}: results do not match the grid {shape}")
        region = StartRegion(
            path=str(path),
            x_m=x,
            y_m=y,
            theta_rad=th,
            theta_periodic=bool(items["theta_periodic"]),
            results=results,
            table=str(items["table"]),
            table_fingerprint=str(items["table_fingerprint"]),
            criterion=Criterion(**json.loads(str(items["criterion"]))),
            setup=json.loads(str(items["setup"])),
        )
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise RegionError(f"{path} is not a complete start-region file ({exc})") from None
    with _LOCK:
        _CACHE[str(path)] = region
    return region


# Loaded when the config is checked (qbotd.config.control: before any loop runs), read by
# the loop thread when a start is applied, so a start does no file I/O. Written under _LOCK.
_CACHE: dict[str, StartRegion] = {}
_LOCK = threading.Lock()


def cached_region(path: Path | str) -> StartRegion:
    """The region at ``path`` as loaded by the config check (read now if it was not)."""
    with _LOCK:
        region = _CACHE.get(str(path))
    return region if region is not None else load_region(path)
