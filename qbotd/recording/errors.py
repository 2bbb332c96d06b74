"""Errors of the recording layer.

RecordingError(RuntimeError)
└── RepairError(RecordingError)   a recording could not be read or rewritten
"""

from __future__ import annotations

__all__ = ["RecordingError", "RepairError"]


class RecordingError(RuntimeError):
    """Base of every error raised by qbotd.recording."""


class RepairError(RecordingError):
    """A truncated recording could not be repaired (nothing decodable, or the CLI failed)."""
