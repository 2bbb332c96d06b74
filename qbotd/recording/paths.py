"""Names of recording files: one per run, and the provisional one opened before a run."""

from __future__ import annotations

import datetime
import os
from pathlib import Path
from typing import Final

__all__ = ["PENDING_SUFFIX", "default_recording_path", "pending_path", "stale_pending"]

# ``.<robot>-next-<pid>.rrd.pending``: hidden, and not ``*.rrd``, so the repair on start-up
# and other tools never take it for a run; it holds a header and the blueprint only.
PENDING_SUFFIX: Final = ".rrd.pending"


def default_recording_path(directory: Path, *, robot_id: str = "qbot") -> Path:
    """``<directory>/qbotd-<robot>-<UTC date-time, ms>.rrd``, made unique with a ``-N`` suffix."""
    now = datetime.datetime.now(datetime.UTC)
    stamp = now.strftime("%Y%m%dT%H%M%S") + f".{now.microsecond // 1000:03d}"
    path = directory / f"qbotd-{robot_id}-{stamp}.rrd"
    return _unused(path)


def _unused(path: Path) -> Path:
    """``path``, or ``path`` with the first ``-N`` suffix that names no existing file."""
    candidate, n = path, 1
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
    return candidate


def pending_path(directory: Path, *, robot_id: str = "qbot") -> Path:
    """The provisional file this process opens the next run's recording in."""
    return directory / f".{robot_id}-next-{os.getpid()}{PENDING_SUFFIX}"


def stale_pending(directory: Path) -> list[Path]:
    """Provisional files left by processes that no longer run (killed while idle)."""
    stale: list[Path] = []
    for path in directory.glob(f".*-next-*{PENDING_SUFFIX}"):
        pid = path.name[: -len(PENDING_SUFFIX)].rpartition("-")[2]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            stale.append(path)
    return stale


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
