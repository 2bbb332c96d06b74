"""The optimiser behind ``fit-nn``: MATLAB trainlm's Levenberg-Marquardt and the initial guess.

:func:`levenberg_marquardt` solves (J'J + mu I) dp = -J'e, accepts the step and divides mu
by 10 if the error fell, else multiplies mu by 10 and retries; mu starts at 1e-3 and the
iteration stops above 1e10. Plain numpy, bit-for-bit reproducible for the same BLAS
thread count (the fitting workers use one thread each: :mod:`gains.nnpool`).

:func:`initial_guess`: the first layer's 7 tanh steps spread evenly over the normalised
time range [-1, 1] (centres jittered, slopes 2..5 with random sign, so each step spans
about a sixth of the horizon, as Nguyen-Widrow intends); the second layer drawn N(0, 1)
with biases N(0, 0.5^2); the output layer then solved by linear least squares.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final

import numpy as np

from gains.nn import HIDDEN, N_PARAMS
from gains.reference import FloatArray

__all__ = ["initial_guess", "levenberg_marquardt"]

_MU_START: Final = 1e-3
_MU_DECREASE: Final = 0.1
_MU_INCREASE: Final = 10.0
_MU_MAX: Final = 1e10
_MIN_GRADIENT: Final = 1e-12


def initial_guess(rng: np.random.Generator, x: FloatArray, y: FloatArray) -> FloatArray:
    """A starting point for one [1, 7, 7, 1] network fitted to (x, y) (module docstring)."""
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
