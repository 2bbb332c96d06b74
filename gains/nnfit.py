"""Fit the six gain networks to a table by Levenberg-Marquardt, seeded and reproducible.

Each entry's network is fitted on its own: the training set is the table's grid (every
``stride``-th sample; by default the stride that leaves about ``AUTO_SAMPLES`` samples,
plenty for 78 parameters of a smooth K(t)), in normalised units (nn module docstring). A
restart draws an initial guess, then Levenberg-Marquardt minimises the sum of squared
errors with the analytic Jacobian from :func:`gains.nn.jacobian`. After each restart the
network is checked off the grid, at every one of the table's interval midpoints (where the
Hermite table is exact to ~1e-10), and restarts stop once the max error there is within
``target_fraction`` of the entry's range; the best restart is kept.
:func:`gains.nnpool.fit_networks_parallel` fits the six entries in worker processes.

Two implementations of the algorithm (``FitOptions.method``):

- ``"trainlm"`` (default): the Levenberg-Marquardt iteration of MATLAB's ``trainlm``, which
  the thesis used (:mod:`gains.nnlm`). Plain numpy, bit-for-bit reproducible.
- ``"minpack"``: scipy.optimize.least_squares(method="lm") (MINPACK lmder). It converges as
  well, but with scipy 1.17.1 it is not reproducible within one process: from the same
  start, residuals and Jacobians, its step differs depending on earlier calls in the
  process (measured: identical f and J at the first two evaluations, a different third
  point). Use it for comparison, not for a shipped file.

Initial guess: :func:`gains.nnlm.initial_guess`.

Reproducibility: entry e's generator is ``SeedSequence(seed).spawn(6)[e]``, so with
``trainlm`` the same seed gives the same weights bit for bit on the same machine and
library build, and an entry fitted alone equals the same entry in a full fit.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from gains.errors import GainsError
from gains.nn import (
    ENTRY_NAMES,
    NetworkGains,
    entry_scales,
    forward,
    jacobian,
    table_identity,
)
from gains.nnlm import initial_guess, levenberg_marquardt
from gains.nnoptions import (
    AUTO_SAMPLES,
    METHODS,
    EntryFit,
    FitOptions,
    FitProgress,
    ProgressCallback,
)
from gains.reference import FloatArray
from gains.table import GainTable

__all__ = [
    "AUTO_SAMPLES",
    "METHODS",
    "EntryFit",
    "FitOptions",
    "FitProgress",
    "ProgressCallback",
    "fit_data",
    "fit_entry",
    "fit_networks",
    "levenberg_marquardt",
    "network_from_fits",
    "training_data",
    "TrainingData",
]

_log = logging.getLogger(__name__)


def _train(
    p0: FloatArray, x: FloatArray, y: FloatArray, options: FitOptions
) -> tuple[FloatArray, int]:
    def residual(p: FloatArray) -> FloatArray:
        return np.asarray(forward(p, x) - y)

    def jac(p: FloatArray) -> FloatArray:
        return jacobian(p, x)

    if options.method == "trainlm":
        return levenberg_marquardt(residual, jac, p0, epochs=options.epochs)
    result = least_squares(residual, p0, jac=jac, method="lm", max_nfev=options.epochs)
    return np.asarray(result.x, dtype=np.float64), int(result.nfev)


@dataclass(frozen=True, slots=True)
class TrainingData:
    """One entry's normalised training set (x, y on the grid) and check set (midpoints)."""

    index: int
    x: FloatArray
    y: FloatArray
    x_check: FloatArray
    y_check: FloatArray


def training_data(table: GainTable, index: int, stride: int) -> TrainingData:
    """Entry ``index``'s training samples (every ``stride``-th) and its check samples at
    every interval midpoint, where the Hermite table gives (y0 + y1) / 2 + dt (m0 - m1) / 8."""
    if not 0 <= index < 6:
        raise GainsError(f"gain entry index must be 0..5, got {index}")
    scales = entry_scales(table.gains)
    center, half = scales.center[index], 0.5 * scales.scale[index]
    n = len(table.times)
    values = table.gains.reshape(n, 6)[:, index]
    slopes = table.gains_dot.reshape(n, 6)[:, index]
    mids = 0.5 * (table.times[:-1] + table.times[1:])
    mid_values = 0.5 * (values[:-1] + values[1:]) + table.dt_s * (slopes[:-1] - slopes[1:]) / 8
    return TrainingData(
        index=index,
        x=2.0 * table.times[::stride] / table.duration - 1.0,
        y=(values[::stride] - center) / half,
        x_check=2.0 * mids / table.duration - 1.0,
        y_check=(mid_values - center) / half,
    )


def fit_data(
    data: TrainingData, options: FitOptions, progress: ProgressCallback | None = None
) -> EntryFit:
    """Fit one entry's network to ``data``: restarts until the target or max_restarts."""
    name = ENTRY_NAMES[data.index]
    rng = np.random.default_rng(np.random.SeedSequence(options.seed).spawn(6)[data.index])
    x, y = data.x, data.y
    start = time.perf_counter()
    best: tuple[float, float, FloatArray] | None = None
    epochs_total = 0
    restart = 0
    for restart in range(1, options.max_restarts + 1):
        params, epochs = _train(initial_guess(rng, x, y), x, y, options)
        epochs_total += epochs
        err = forward(params, data.x_check) - data.y_check
        # Normalised units span 2 per range: halve to get fractions of the range.
        max_fraction = float(np.abs(err).max()) / 2.0
        rms_fraction = float(np.sqrt(np.mean(err * err))) / 2.0
        if not math.isfinite(max_fraction):
            max_fraction = math.inf
        if best is None or max_fraction < best[0]:
            best = (max_fraction, rms_fraction, params)
        done = best[0] <= options.target_fraction or restart == options.max_restarts
        _log.debug("%s restart %d: max %.2e of range", name, restart, max_fraction)
        if progress is not None:
            progress(
                FitProgress(
                    entry=name,
                    index=data.index,
                    restart=restart,
                    epochs=epochs,
                    max_fraction=max_fraction,
                    rms_fraction=rms_fraction,
                    best_max_fraction=best[0],
                    elapsed_s=time.perf_counter() - start,
                    done=done,
                )
            )
        if done:
            break
    if best is None:  # unreachable: max_restarts >= 1 is validated
        raise GainsError("no restart ran")
    return EntryFit(
        entry=name,
        params=best[2],
        restarts=restart,
        epochs=epochs_total,
        max_fraction=best[0],
        rms_fraction=best[1],
        elapsed_s=time.perf_counter() - start,
    )


def fit_entry(
    table: GainTable,
    index: int,
    options: FitOptions | None = None,
    progress: ProgressCallback | None = None,
) -> EntryFit:
    """Fit the network of entry ``index`` (0..5, ENTRY_NAMES order) of ``table``."""
    options = options or FitOptions()
    data = training_data(table, index, options.stride_for(len(table.times)))
    return fit_data(data, options, progress)


def network_from_fits(
    table: GainTable,
    fits: list[EntryFit],
    options: FitOptions,
    *,
    elapsed_s: float,
    command: str = "",
    jobs: int = 1,
) -> NetworkGains:
    """The six fitted entries as one NetworkGains recording its table and training."""
    scales = entry_scales(table.gains)
    stride = options.stride_for(len(table.times))
    meta: dict[str, Any] = {
        "table": table_identity(table),
        "training": {
            "algorithm": "Levenberg-Marquardt, analytic Jacobian",
            "method": options.method,
            "seed": options.seed,
            "epochs": options.epochs,
            "max_restarts": options.max_restarts,
            "target_fraction": options.target_fraction,
            "stride": stride,
            "samples": len(table.times[::stride]),
            "jobs": jobs,
            "elapsed_s": round(elapsed_s, 3),
            "entries": [fit.record() for fit in fits],
        },
        "command": command,
    }
    return NetworkGains(
        params=np.stack([fit.params for fit in fits]),
        center=scales.center,
        scale=scales.scale,
        duration_s=table.duration,
        meta=meta,
    )


def fit_networks(
    table: GainTable,
    options: FitOptions | None = None,
    progress: ProgressCallback | None = None,
    *,
    command: str = "",
) -> NetworkGains:
    """Fit all six networks to ``table`` in this process, one after the other."""
    options = options or FitOptions()
    start = time.perf_counter()
    fits = [fit_entry(table, index, options, progress) for index in range(6)]
    return network_from_fits(
        table, fits, options, elapsed_s=time.perf_counter() - start, command=command
    )
