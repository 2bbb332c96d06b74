"""Table interpolation and gain networks against an independent, tighter Riccati solve.

The truth is :func:`gains.riccati.dense_gain` (DOP853 at rtol 1e-13, atol 1e-15, dense
output), evaluated at seeded random times strictly between grid points (each at least
0.1 % of a step from both ends of its interval), where an interpolant is weakest. Both
approximators are called one time at a time through ``gain_at(t, out)``, exactly as the
control loop calls them, which also gives the evaluation time per call.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from gains.errors import GainsError
from gains.nn import ACCEPT_FRACTION, ENTRY_NAMES, NetworkGains, entry_scales
from gains.reference import FloatArray
from gains.riccati import dense_gain
from gains.table import GainTable

__all__ = [
    "DENSE_ATOL",
    "DENSE_RTOL",
    "TABLE_GOAL",
    "Comparison",
    "ErrorStats",
    "compare",
    "measure",
    "off_grid_times",
]

DENSE_RTOL: Final = 1e-13
DENSE_ATOL: Final = 1e-15
TABLE_GOAL: Final = 1e-6
_TIMING_REPEATS: Final = 3

GainAt = Callable[[float, FloatArray], FloatArray]


@dataclass(frozen=True, slots=True)
class ErrorStats:
    """One approximator against the truth: max and RMS absolute error per entry (2, 3)."""

    name: str
    max_abs: FloatArray
    rms: FloatArray
    us_per_call: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, entries keyed by name."""
        return {
            "max_abs": dict(zip(ENTRY_NAMES, self.max_abs.ravel().tolist(), strict=True)),
            "rms": dict(zip(ENTRY_NAMES, self.rms.ravel().tolist(), strict=True)),
            "us_per_call": self.us_per_call,
        }


@dataclass(frozen=True, slots=True)
class Comparison:
    """The result of :func:`compare`: errors of the table and (if given) the networks."""

    samples: int
    seed: int
    range: FloatArray
    scale: FloatArray
    table: ErrorStats
    network: ErrorStats | None

    @property
    def tolerance(self) -> FloatArray:
        """The network bound per entry: 1 % of the (floored) range (gains.nn.entry_scales)."""
        return np.asarray(ACCEPT_FRACTION * self.scale)

    @property
    def table_ok(self) -> bool:
        """The table is within TABLE_GOAL everywhere."""
        return bool((self.table.max_abs <= TABLE_GOAL).all())

    @property
    def network_ok(self) -> bool | None:
        """The networks are within 1 % of each entry's range (None if not compared)."""
        if self.network is None:
            return None
        return bool((self.network.max_abs <= self.tolerance).all())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "samples": self.samples,
            "seed": self.seed,
            "truth": {"method": "DOP853 dense output", "rtol": DENSE_RTOL, "atol": DENSE_ATOL},
            "range": dict(zip(ENTRY_NAMES, self.range.ravel().tolist(), strict=True)),
            "scale": dict(zip(ENTRY_NAMES, self.scale.ravel().tolist(), strict=True)),
            "table": self.table.to_dict(),
            "table_goal": TABLE_GOAL,
            "table_ok": self.table_ok,
            "network": None if self.network is None else self.network.to_dict(),
            "network_goal_fraction_of_range": ACCEPT_FRACTION,
            "network_ok": self.network_ok,
        }


def off_grid_times(table: GainTable, samples: int, seed: int) -> FloatArray:
    """``samples`` seeded random times in (t_k, t_k+1) intervals, never on the grid."""
    if samples < 1:
        raise GainsError(f"samples must be >= 1, got {samples}")
    rng = np.random.default_rng(seed)
    intervals = rng.integers(0, len(table.times) - 1, samples)
    within = rng.uniform(0.001, 0.999, samples)
    return np.asarray((intervals + within) * table.dt_s)


def measure(name: str, gain_at: GainAt, times: FloatArray, truth: FloatArray) -> ErrorStats:
    """Errors of ``gain_at`` at ``times`` against ``truth`` (M, 2, 3), and its time per call."""
    values = np.empty((len(times), 2, 3))
    for i, t in enumerate(times.tolist()):
        gain_at(t, values[i])
    error = values - truth
    out = np.empty((2, 3))
    runs = []
    for _ in range(_TIMING_REPEATS):
        start = time.perf_counter()
        for t in times.tolist():
            gain_at(t, out)
        runs.append((time.perf_counter() - start) / len(times))
    return ErrorStats(
        name=name,
        max_abs=np.abs(error).max(axis=0),
        rms=np.sqrt(np.mean(error * error, axis=0)),
        us_per_call=1e6 * statistics.median(runs),
    )


def compare(
    table: GainTable,
    network: NetworkGains | None = None,
    *,
    samples: int = 10_000,
    seed: int = 0,
) -> Comparison:
    """Measure the table (and the networks, fitted to this table) against a tighter solve."""
    if network is not None:
        network.check_matches(table)
    times = off_grid_times(table, samples, seed)
    truth = dense_gain(
        table.reference,
        table.weights,
        duration_s=table.duration,
        rtol=DENSE_RTOL,
        atol=DENSE_ATOL,
    )(times)
    scales = entry_scales(table.gains)
    return Comparison(
        samples=samples,
        seed=seed,
        range=scales.range.reshape(2, 3),
        scale=scales.scale.reshape(2, 3),
        table=measure("table", table.gain_at, times, truth),
        network=None if network is None else measure("network", network.gain_at, times, truth),
    )
