"""qbotd: the control daemon that wires gains and drivers into a fixed-rate loop."""

from __future__ import annotations

from qbotd import _blas  # noqa: F401  (first: before numpy loads)

__all__ = ["__version__"]

__version__ = "0.1.0"
