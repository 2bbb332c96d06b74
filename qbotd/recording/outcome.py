"""What the run recordings report: their state (for the status) and each run's outcome."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

__all__ = ["RecordingState", "RunRecording", "free_space"]


@dataclass(frozen=True, slots=True)
class RecordingState:
    """What the recordings are doing, for the status.

    state: "waiting" (no run yet), "recording", "recorded" (the last run's file is complete),
    "failed" (the current or last run is not, or not fully, recorded); path: that run's
    file; error: why it failed (None otherwise); dropped: records lost to a full buffer
    since the daemon started.
    """

    state: str
    path: str | None = None
    error: str | None = None
    dropped: int = 0

    def to_dict(self) -> dict[str, str | int | None]:
        return {"state": self.state, "path": self.path, "error": self.error,
                "dropped": self.dropped}  # fmt: skip


@dataclass(frozen=True, slots=True)
class RunRecording:
    """One run's outcome: its complete file (None if it has none) or why not; dropped:
    records of the run lost to a full buffer."""

    path: Path | None
    error: str | None
    dropped: int = 0


def free_space(path: Path | None) -> str:
    """`` (N bytes free on its file system)``, for error messages; empty if unknown."""
    if path is None:
        return ""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        return ""
    return f" ({free} bytes free on its file system)"
