"""Fit the six gain networks to a table by Levenberg-Marquardt, seeded and reproducible.

Each entry's network is fitted on its own: the training set is the table's grid (every
``stride``-th sample), in normalised units (nn module docstring). A restart draws an
initial guess, then Levenberg-Marquardt minimises the sum of squared errors with the
analytic Jacobian from :func:`gains.nn.jacobian`. After each restart the network is
checked off the grid, at the table's interval midpoints (where the Hermite table is exact
to ~1e-10), and restarts stop once the max error there is within ``target_fraction`` of
the entry's range; the best restart is kept.

Two implementations of the algorithm (``FitOptions.method``):

- ``"trainlm"`` (default): the Levenberg-Marquardt iteration of MATLAB's ``trainlm``, which
  the thesis used: solve (J'J + mu I) dp = -J'e, accept and divide mu by 10 if the error
  fell, else multiply mu by 10 and retry; mu starts at 1e-3, stops above 1e10. Plain numpy,
  bit-for-bit reproducible.
- ``"minpack"``: scipy.optimize.least_squares(method="lm") (MINPACK lmder). It converges as
  well, but with scipy 1.17.1 it is not reproducible within one process: from the same
  start, residuals and Jacobians, its step differs depending on earlier calls in the
  process (measured: identical f and J at the first two evaluations, a different third
  point). Use it for comparison, not for a shipped file.

Initial guess: the first layer's 7 tanh steps are spread evenly over the normalised time
range [-1, 1] (centres jittered, slopes 2..5 with random sign, so each step spans about a
sixth of the horizon, as Nguyen-Widrow intends); the second layer is drawn N(0, 1) with
biases N(0, 0.5^2); the output layer is then solved by linear least squares.

Reproducibility: entry e's generator is ``SeedSequence(seed).spawn(6)[e]``, so with
``trainlm`` the same seed gives the same weights bit for bit on the same machine and
library build, and an entry fitted alone equals the same entry in a full fit.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np
from scipy.optimize import least_squares

from gains.errors import GainsError
from gains.nn import (
    ENTRY_NAMES,
    HIDDEN,
    N_PARAMS,
    NetworkGains,
    entry_scales,
    forward,
    jacobian,
    table_identity,
)
from gains.reference import FloatArray
from gains.table import GainTable

__all__ = [
    "METHODS",
    "EntryFit",
    "FitOptions",
    "FitProgress",
    "ProgressCallback",
    "fit_entry",
    "fit_networks",
    "levenberg_marquardt",
]

_log = logging.getLogger(__name__)

Method = Literal["trainlm", "minpack"]
METHODS: Final = ("trainlm", "minpack")
_MU_START: Final = 1e-3
_MU_DECREASE: Final = 0.1
_MU_INCREASE: Final = 10.0
_MU_MAX: Final = 1e10
_MIN_GRADIENT: Final = 1e-12


@dataclass(frozen=True, slots=True)
class FitOptions:
    """How hard to train.

    seed: master seed; epochs: LM iterations per restart (for ``minpack``, function
    evaluations); max_restarts: upper bound on restarts per entry; target_fraction: stop
    restarting once the off-grid max error is within this fraction of the entry's range
    (default a fifth of the 1 % goal); stride: train on every stride-th grid sample;
    method: ``trainlm`` or ``minpack`` (module docstring).
    """

    seed: int = 0
    epochs: int = 300
    max_restarts: int = 8
    target_fraction: float = 0.002
    stride: int = 1
    method: Method = "trainlm"

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise GainsError(f"seed must be >= 0, got {self.seed}")
        if self.epochs < 1:
            raise GainsError(f"epochs must be >= 1, got {self.epochs}")
        if self.method not in METHODS:
            raise GainsError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.max_restarts < 1:
            raise GainsError(f"max_restarts must be >= 1, got {self.max_restarts}")
        if not (math.isfinite(self.target_fraction) and self.target_fraction > 0.0):
            raise GainsError(f"target_fraction must be a number > 0, got {self.target_fraction}")
        if self.stride < 1:
            raise GainsError(f"stride must be >= 1, got {self.stride}")


@dataclass(frozen=True, slots=True)
class FitProgress:
    """One finished restart: which entry, how it went, and the best so far.

    Errors are fractions of the entry's (floored) range, measured off the grid.
    """

    entry: str
    index: int
    restart: int
    epochs: int
    max_fraction: float
    rms_fraction: float
    best_max_fraction: float
    elapsed_s: float
    done: bool


ProgressCallback = Callable[[FitProgress], None]


@dataclass(frozen=True, slots=True)
class EntryFit:
    """The kept network of one entry and its training record."""

    entry: str
    params: FloatArray
    restarts: int
    epochs: int
    max_fraction: float
    rms_fraction: float
    elapsed_s: float

    def record(self) -> dict[str, Any]:
        """JSON-ready summary for the network file's metadata."""
        return {
            "entry": self.entry,
            "restarts": self.restarts,
            "epochs": self.epochs,
            "max_error_fraction_of_range": self.max_fraction,
            "rms_error_fraction_of_range": self.rms_fraction,
            "elapsed_s": round(self.elapsed_s, 3),
        }


def _initial_guess(rng: np.random.Generator, x: FloatArray, y: FloatArray) -> FloatArray:
    centres = np.linspace(-1.0, 1.0, HIDDEN) + rng.uniform(-0.1, 0.1, HIDDEN)
    w1 = rng.choice([-1.0, 1.0], HIDDEN) * rng.uniform(2.0, 5.0, HIDDEN)
    p = np.empty(N_PARAMS)
    p[:HIDDEN] = w1
    p[HIDDEN : 2 * HIDDEN] = -w1 * centres
    p[2 * HIDDEN : 2 * HIDDEN + HIDDEN * HIDDEN] = rng.normal(0.0, 1.0, HIDDEN * HIDDEN)
    p[2 * HIDDEN + HIDDEN * HIDDEN : 3 * HIDDEN + HIDDEN * HIDDEN] = rng.normal(0.0, 0.5, HIDDEN)
    p[-HIDDEN - 1 :] = 0.0
    # Output layer by linear least squares on the hidden-2 activations.
    w2 = p[2 * HIDDEN : 2 * HIDDEN + HIDDEN * HIDDEN].reshape(HIDDEN, HIDDEN)
    h1 = np.tanh(np.multiply.outer(x, w1) + p[HIDDEN : 2 * HIDDEN])
    h2 = np.tanh(h1 @ w2.T + p[2 * HIDDEN + HIDDEN * HIDDEN : 3 * HIDDEN + HIDDEN * HIDDEN])
    design = np.column_stack([h2, np.ones(len(x))])
    p[-HIDDEN - 1 :] = np.linalg.lstsq(design, y, rcond=None)[0]
    return p


def levenberg_marquardt(
    residual: Callable[[FloatArray], FloatArray],
    jac: Callable[[FloatArray], FloatArray],
    p0: FloatArray,
    *,
    epochs: int,
) -> tuple[FloatArray, int]:
    """MATLAB trainlm's iteration from p0; returns the parameters and the epochs run.

    Stops after ``epochs`` accepted steps, when mu exceeds 1e10 (no step lowers the
    error), or when the gradient J'e is below 1e-12 everywhere.
    """
    p = p0.copy()
    e = residual(p)
    sse = float(e @ e)
    mu = _MU_START
    identity = np.eye(len(p))
    for epoch in range(epochs):
        j = jac(p)
        gradient = j.T @ e
        if float(np.abs(gradient).max()) < _MIN_GRADIENT:
            return p, epoch
        hessian = j.T @ j
        while True:
            try:
                step = np.linalg.solve(hessian + mu * identity, -gradient)
            except np.linalg.LinAlgError:
                step = None
            if step is not None:
                trial = p + step
                e_trial = residual(trial)
                sse_trial = float(e_trial @ e_trial)
                if sse_trial < sse:
                    p, e, sse = trial, e_trial, sse_trial
                    mu *= _MU_DECREASE
                    break
            mu *= _MU_INCREASE
            if mu > _MU_MAX:
                return p, epoch
    return p, epochs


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


def _normalised_data(
    table: GainTable, index: int, stride: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Training (x, y) on the grid and check (x, y) at interval midpoints, normalised."""
    scales = entry_scales(table.gains)
    center, half = scales.center[index], 0.5 * scales.scale[index]
    duration = table.duration
    times = table.times[::stride]
    values = table.gains.reshape(len(table.times), 6)[::stride, index]
    mids = 0.5 * (table.times[:-1] + table.times[1:])
    mid_values = np.array([table.gain_at(float(t))[divmod(index, 3)] for t in mids])
    return (
        2.0 * times / duration - 1.0,
        (values - center) / half,
        2.0 * mids / duration - 1.0,
        (mid_values - center) / half,
    )


def fit_entry(
    table: GainTable,
    index: int,
    options: FitOptions | None = None,
    progress: ProgressCallback | None = None,
) -> EntryFit:
    """Fit the network of entry ``index`` (0..5, ENTRY_NAMES order) of ``table``."""
    options = options or FitOptions()
    if not 0 <= index < 6:
        raise GainsError(f"gain entry index must be 0..5, got {index}")
    name = ENTRY_NAMES[index]
    rng = np.random.default_rng(np.random.SeedSequence(options.seed).spawn(6)[index])
    x, y, x_check, y_check = _normalised_data(table, index, options.stride)
    start = time.perf_counter()
    best: tuple[float, float, FloatArray] | None = None
    epochs_total = 0
    restart = 0
    for restart in range(1, options.max_restarts + 1):
        params, epochs = _train(_initial_guess(rng, x, y), x, y, options)
        epochs_total += epochs
        err = forward(params, x_check) - y_check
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
                    index=index,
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


def fit_networks(
    table: GainTable,
    options: FitOptions | None = None,
    progress: ProgressCallback | None = None,
    *,
    command: str = "",
) -> NetworkGains:
    """Fit all six networks to ``table``; the result records its source table and training."""
    options = options or FitOptions()
    start = time.perf_counter()
    fits = [fit_entry(table, index, options, progress) for index in range(6)]
    scales = entry_scales(table.gains)
    meta: dict[str, Any] = {
        "table": table_identity(table),
        "training": {
            "algorithm": "Levenberg-Marquardt, analytic Jacobian",
            "method": options.method,
            "seed": options.seed,
            "epochs": options.epochs,
            "max_restarts": options.max_restarts,
            "target_fraction": options.target_fraction,
            "stride": options.stride,
            "samples": len(table.times[:: options.stride]),
            "elapsed_s": round(time.perf_counter() - start, 3),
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
