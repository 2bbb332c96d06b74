"""What ``fit-nn`` is asked to do and what it reports: options, progress, one entry's fit."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final, Literal

from gains.errors import GainsError
from gains.reference import FloatArray

__all__ = [
    "AUTO_SAMPLES",
    "METHODS",
    "EntryFit",
    "FitOptions",
    "FitProgress",
    "Method",
    "ProgressCallback",
]

Method = Literal["trainlm", "minpack"]
METHODS: Final = ("trainlm", "minpack")
AUTO_SAMPLES: Final = 500


@dataclass(frozen=True, slots=True)
class FitOptions:
    """How hard to train.

    seed: master seed; epochs: LM iterations per restart (for ``minpack``, function
    evaluations); max_restarts: upper bound on restarts per entry; target_fraction: stop
    restarting once the off-grid max error is within this fraction of the entry's range
    (default half the 1 % goal); stride: train on every stride-th grid sample, 0 for
    the stride that leaves about AUTO_SAMPLES; method: ``trainlm`` or ``minpack``.
    """

    seed: int = 0
    epochs: int = 2000
    max_restarts: int = 8
    target_fraction: float = 0.005
    stride: int = 0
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
        if self.stride < 0:
            raise GainsError(f"stride must be >= 0 (0: automatic), got {self.stride}")

    def stride_for(self, samples: int) -> int:
        """The stride used on a table of ``samples`` grid samples."""
        return self.stride or max(1, (samples - 1) // AUTO_SAMPLES)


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
