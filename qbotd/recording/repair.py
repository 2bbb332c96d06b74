"""Check and repair .rrd files with Rerun's own CLI (``rerun rrd verify`` / ``rrd merge``).

A recording cut short (process killed) has no footer and may end in a partial chunk;
``rerun rrd merge --continue-on-error`` rewrites every decodable chunk into a complete file.
"""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path
from typing import Final

from qbotd.recording.errors import RepairError

__all__ = ["has_footer", "repair_incomplete", "repair_rrd", "verify_rrd"]

logger = logging.getLogger(__name__)

CLI_TIMEOUT_S: Final = 120.0
TRUNCATED_SUFFIX: Final = ".truncated"


def _rerun(*args: str) -> subprocess.CompletedProcess[str]:
    # The rerun CLI ships inside rerun-sdk; reach it through this interpreter, not PATH.
    return subprocess.run(
        [sys.executable, "-m", "rerun", *args],
        capture_output=True, text=True, timeout=CLI_TIMEOUT_S, check=False,
    )  # fmt: skip


def verify_rrd(path: Path) -> tuple[bool, str]:
    """``rerun rrd verify``: (accepted, the CLI's message)."""
    done = _rerun("rrd", "verify", str(path))
    return done.returncode == 0, (done.stdout + done.stderr).strip()


def has_footer(path: Path) -> bool:
    """Whether the file ends with a complete RRD footer (i.e. it was closed properly)."""
    import rerun_bindings

    try:
        return bool(rerun_bindings.check_for_rrd_footer(str(path)))
    except (OSError, ValueError, RuntimeError):
        return False


def _holds_a_recording(path: Path) -> bool:
    import rerun.chunk

    try:
        return bool(rerun.chunk.RrdReader(path).recordings())
    except (OSError, ValueError, RuntimeError):
        return False


def repair_rrd(path: Path, *, out: Path | None = None) -> Path:
    """Rewrite the decodable part of ``path`` into a complete recording and verify it.

    out: where to write (default: in place; the original is kept as ``<path>.truncated``).
    Returns the repaired file. Raises RepairError when nothing could be recovered.
    """
    if not path.is_file():
        raise RepairError(f"{path} does not exist")
    target = out or path
    tmp = target.with_name(target.name + ".repairing")
    done = _rerun("rrd", "merge", "--continue-on-error", str(path), "-o", str(tmp))
    if not tmp.is_file() or tmp.stat().st_size == 0:
        tmp.unlink(missing_ok=True)
        raise RepairError(f"nothing decodable in {path}: {done.stderr.strip()[-300:]}")
    if not _holds_a_recording(tmp):
        tmp.unlink(missing_ok=True)
        raise RepairError(f"nothing decodable in {path}")
    ok, message = verify_rrd(tmp)
    if not ok:
        tmp.unlink(missing_ok=True)
        raise RepairError(f"repaired copy of {path} still fails verification: {message[-300:]}")
    if out is None:
        path.replace(path.with_name(path.name + TRUNCATED_SUFFIX))
    tmp.replace(target)
    logger.info("repaired %s -> %s", path, target)
    return target


def repair_incomplete(directory: Path) -> list[Path]:
    """Repair every .rrd in ``directory`` left without a footer (for the daemon's start-up)."""
    repaired: list[Path] = []
    for path in sorted(directory.glob("*.rrd")):
        if has_footer(path):
            continue
        try:
            repaired.append(repair_rrd(path))
        except RepairError as exc:
            logger.warning("cannot repair %s: %s", path, exc)
    return repaired
