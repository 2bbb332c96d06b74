"""Rerun recordings of qbotd runs: the recorder, the blueprint, compaction, repair of cut-short
files, and the benchmark (``python -m qbotd.recording.bench``)."""

from __future__ import annotations

from qbotd.recording.blueprint import TIMELINE, make_blueprint
from qbotd.recording.compact import compact_rrd
from qbotd.recording.errors import RecordingError, RepairError
from qbotd.recording.paths import default_recording_path
from qbotd.recording.recorder import Recorder, RecorderCounters
from qbotd.recording.repair import has_footer, repair_incomplete, repair_rrd, verify_rrd

__all__ = [
    "TIMELINE",
    "Recorder",
    "RecorderCounters",
    "RecordingError",
    "RepairError",
    "compact_rrd",
    "default_recording_path",
    "has_footer",
    "make_blueprint",
    "repair_incomplete",
    "repair_rrd",
    "verify_rrd",
]
