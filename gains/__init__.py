"""Offline gain toolchain: references, Riccati gain tables, controllability, network fit.

The daemon needs only :func:`load_table` and :class:`GainTable`; the rest builds tables.
"""

from __future__ import annotations

from gains import _blas  # noqa: F401  (first: before numpy loads)
from gains.build import build_table
from gains.errors import GainsError, SolverError, TableError, TrajectoryError, WeightsError
from gains.reference import Reference, WheelLimits
from gains.table import GainTable
from gains.tablefile import load_table, save_table
from gains.trajectories import Circle, FigureEight, Line, WaypointCurve, load_waypoints
from gains.weights import Weights, load_weights

__all__ = [
    "Circle",
    "FigureEight",
    "GainTable",
    "GainsError",
    "Line",
    "Reference",
    "SolverError",
    "TableError",
    "TrajectoryError",
    "WaypointCurve",
    "Weights",
    "WeightsError",
    "WheelLimits",
    "build_table",
    "load_table",
    "load_waypoints",
    "load_weights",
    "save_table",
]
