"""Calibration of a robot from what it did: ``qbotd calibrate`` fits the speed scales and
the latencies of a recorded run (qbotd.calibration.fit); the online estimator adapts the
forward-speed correction during a run (qbotd.calibration.online)."""

from __future__ import annotations

from qbotd.calibration.fit import Calibration, FitLimits, calibrate_run
from qbotd.calibration.fragment import fragment, table
from qbotd.calibration.recorded import CalibrationError, RecordedRun, read_recording

__all__ = [
    "Calibration",
    "CalibrationError",
    "FitLimits",
    "RecordedRun",
    "calibrate_run",
    "fragment",
    "read_recording",
    "table",
]
