"""Errors of the gains layer.

    GainsError (ValueError)
    ├── TrajectoryError       a reference is malformed or the robot cannot drive it
    ├── WeightsError           Q, R or F is not of the right shape or definiteness
    ├── SolverError            the Riccati or Gramian integration failed
    └── TableError             a gain-table file is corrupt, truncated or of another version

Every message names the offending value (and, for references, the time).
"""

from __future__ import annotations

__all__ = ["GainsError", "SolverError", "TableError", "TrajectoryError", "WeightsError"]


class GainsError(ValueError):
    """Base of every error raised by the gains toolchain."""


class TrajectoryError(GainsError):
    """A reference trajectory is malformed or not drivable."""


class WeightsError(GainsError):
    """LQR weights of the wrong shape or definiteness."""


class SolverError(GainsError):
    """A numerical integration did not succeed."""


class TableError(GainsError):
    """A gain-table file cannot be read as a valid table."""
