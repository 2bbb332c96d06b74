"""qbotd: the control daemon that wires gains and drivers into a fixed-rate loop."""

from __future__ import annotations

__all__ = ["__version__"]

__version__ = "0.1.0"
