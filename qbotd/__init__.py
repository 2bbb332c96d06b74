"""qbotd: the control daemon that wires gains and drivers into a fixed-rate loop."""

from __future__ import annotations

import os

# One BLAS thread unless the environment chose, set before anything loads numpy: the
# reasons and the figures are in drivers/_blas.py, which does the same for drivers.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__all__ = ["__version__"]

__version__ = "0.1.0"
