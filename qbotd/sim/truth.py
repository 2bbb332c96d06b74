"""The run judged on the plant's true pose: settle time, cross- and along-track error, path.

Given the true track (trajectory times, poses) and the nominal at the same times, in plain
numpy, after the run. The settle time is the run summary's (qbotd.runtime.summary.settle_index:
position error under 1 cm and heading error under 0.02 rad to the end). The position error
is split along the nominal heading (along-track: ahead of the reference is positive) and
across it (cross-track: left of it is positive; inwards on the counter-clockwise circle).
The RMS figures are taken after the truth settle time; for a run whose truth never settles
(a steady offset, e.g. the uncorrected 1.2x forward speed) over the run's second half,
and ``rms_from_s`` says which. The path length is exact: the truth has no noise to decimate.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from qbotd.runtime.summary import settle_index

__all__ = ["NO_TRUTH", "TruthSummary", "truth_summary", "wrap_angle"]


@dataclass(frozen=True)
class TruthSummary:
    """The truth figures of one run (deploy/SIMULATION.md), None where they do not exist.

    truth_settle_time_s: None if the truth never settles or the run did not finish.
    truth_rms_from_s: the trajectory time the RMS figures start at.
    effective_actuation_latency_s: the configured actuation latency plus what the link
    adds (qbotd.sim.world_truth), None where it was not measured.
    """

    truth_settle_time_s: float | None
    truth_rms_cross_track_m: float | None
    truth_rms_along_track_m: float | None
    truth_max_position_error_m: float | None
    truth_path_length_m: float
    truth_rms_from_s: float | None = None
    effective_actuation_latency_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values."""
        return asdict(self)


NO_TRUTH = TruthSummary(None, None, None, None, 0.0)  # no run, or too short a track


def wrap_angle(angle_rad: np.ndarray) -> np.ndarray:
    """Angles in [-pi, pi)."""
    return np.asarray(np.remainder(angle_rad + math.pi, 2.0 * math.pi) - math.pi)


def truth_summary(
    t_s: np.ndarray, pose: np.ndarray, nominal: np.ndarray, *, finished: bool = True
) -> TruthSummary:
    """The truth figures of the track ``pose`` (N, 3: x, y, theta) at trajectory times
    ``t_s`` (N,, increasing) against ``nominal`` (N, 3) at the same times."""
    if len(t_s) < 2:
        return NO_TRUTH
    dx, dy = pose[:, 0] - nominal[:, 0], pose[:, 1] - nominal[:, 1]
    c, s = np.cos(nominal[:, 2]), np.sin(nominal[:, 2])
    along, across = c * dx + s * dy, c * dy - s * dx
    position = np.hypot(dx, dy)
    first = settle_index(position, wrap_angle(pose[:, 2] - nominal[:, 2]))
    settle = float(t_s[first]) if first is not None and finished else None
    if first is None:  # a steady offset still gets its figure: over the second half
        first = int(np.searchsorted(t_s, 0.5 * (t_s[0] + t_s[-1])))
    path = float(np.sum(np.hypot(np.diff(pose[:, 0]), np.diff(pose[:, 1]))))
    return TruthSummary(
        truth_settle_time_s=settle,
        truth_rms_cross_track_m=float(np.sqrt(np.mean(across[first:] ** 2))),
        truth_rms_along_track_m=float(np.sqrt(np.mean(along[first:] ** 2))),
        truth_max_position_error_m=float(np.max(position)),
        truth_path_length_m=path,
        truth_rms_from_s=float(t_s[first]),
    )
