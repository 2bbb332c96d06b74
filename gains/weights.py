"""LQR weights Q, R, F: built from diagonals or read from a file, and validated.

Q (3x3) and F (3x3) must be symmetric positive semi-definite and R (2x2) symmetric
positive definite; anything else is a WeightsError naming the matrix and the problem.
A weights file is TOML with full matrices, for example::

    Q = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    R = [[1, 0], [0, 1]]
    F = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]

Keys left out keep the thesis's default (identity).
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gains.errors import WeightsError
from gains.reference import FloatArray

__all__ = ["Weights", "load_weights"]

_SYMMETRY_RTOL = 1e-12


def _check(name: str, matrix: FloatArray, size: int, *, definite: bool) -> FloatArray:
    m = np.array(matrix, dtype=np.float64)
    if m.shape != (size, size):
        raise WeightsError(f"{name} must be {size}x{size}, got shape {m.shape}")
    if not np.isfinite(m).all():
        raise WeightsError(f"{name} has non-finite entries: {m.tolist()}")
    scale = max(1.0, float(np.abs(m).max()))
    if np.abs(m - m.T).max() > _SYMMETRY_RTOL * scale:
        raise WeightsError(f"{name} must be symmetric, got {m.tolist()}")
    lowest = float(np.linalg.eigvalsh(m).min())
    if definite and lowest <= 0.0:
        raise WeightsError(
            f"{name} must be positive definite; its smallest eigenvalue is {lowest:.3g}"
        )
    if not definite and lowest < -1e-12 * scale:
        raise WeightsError(
            f"{name} must be positive semi-definite; its smallest eigenvalue is {lowest:.3g}"
        )
    m.setflags(write=False)
    return m


@dataclass(frozen=True)
class Weights:
    """Validated LQR weights: state error Q, input deviation R, terminal state error F."""

    q: FloatArray = field(default_factory=lambda: np.eye(3))
    r: FloatArray = field(default_factory=lambda: np.eye(2))
    f: FloatArray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _check("Q", self.q, 3, definite=False))
        object.__setattr__(self, "r", _check("R", self.r, 2, definite=True))
        object.__setattr__(self, "f", _check("F", self.f, 3, definite=False))

    @classmethod
    def from_diagonals(
        cls,
        q: Sequence[float] = (1.0, 1.0, 1.0),
        r: Sequence[float] = (1.0, 1.0),
        f: Sequence[float] = (1.0, 1.0, 1.0),
    ) -> Weights:
        """Diagonal weights (the command line's --q, --r, --f)."""
        for name, diag, size in (("Q", q, 3), ("R", r, 2), ("F", f, 3)):
            if len(diag) != size:
                raise WeightsError(f"{name} diagonal needs {size} values, got {len(diag)}")
        return cls(
            np.diag(np.asarray(q, float)),
            np.diag(np.asarray(r, float)),
            np.diag(np.asarray(f, float)),
        )


def load_weights(path: Path) -> Weights:
    """Read full Q, R, F matrices from a TOML file (missing keys stay the identity)."""
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise WeightsError(f"cannot read weights file {path}: {exc}") from exc
    unknown = set(data) - {"Q", "R", "F"}
    if unknown:
        raise WeightsError(f"{path}: unknown keys {sorted(unknown)} (expected Q, R, F)")
    try:
        return Weights(
            np.array(data.get("Q", np.eye(3)), dtype=np.float64),
            np.array(data.get("R", np.eye(2)), dtype=np.float64),
            np.array(data.get("F", np.eye(3)), dtype=np.float64),
        )
    except (ValueError, TypeError) as exc:
        if isinstance(exc, WeightsError):
            raise
        raise WeightsError(f"{path}: matrices must be nested lists of numbers: {exc}") from exc
