"""Check and repair .rrd files with Rerun's own CLI (``rerun rrd verify`` / ``rrd merge``).

A recording cut short (process killed) has no footer and may end in a partial chunk;
``rerun rrd optimize --continue-on-error`` rewrites every decodable chunk into a complete file,
compacted as a closed recording is (qbotd.recording.compact).
"""

from __future__ import annotations

import functools
import importlib.util
import logging
import subprocess
import sys
from pathlib import Path
from typing import Final

from qbotd.recording.errors import RepairError

__all__ = ["has_footer", "repair_incomplete", "repair_rrd", "rerun_cli", "verify_rrd"]

logger = logging.getLogger(__name__)

CLI_TIMEOUT_S: Final = 120.0
TRUNCATED_SUFFIX: Final = ".truncated"


def rerun_cli(*args: str, timeout_s: float = CLI_TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    """Rerun's CLI, the binary shipped inside rerun-sdk (not PATH's): run directly it costs
    0.2 s of CPU; ``python -m rerun`` first imports the SDK (0.7 s)."""
    return subprocess.run(
        [*_cli(), *args], capture_output=True, text=True, timeout=timeout_s, check=False
    )


@functools.cache
def _cli() -> tuple[str, ...]:
    # the package holding the binary (``python -m rerun_cli`` drops the exit status)
    spec = importlib.util.find_spec("rerun_cli")
    binary = Path(spec.origin).with_name("rerun") if spec and spec.origin else None
    if binary is not None and binary.is_file():
        return (str(binary),)
    return (sys.executable, "-m", "rerun")


def verify_rrd(path: Path) -> tuple[bool, str]:
    """``rerun rrd verify``: (accepted, the CLI's message)."""
    done = rerun_cli("rrd", "verify", str(path))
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
    done = rerun_cli("rrd", "optimize", "--continue-on-error", str(path), "-o", str(tmp))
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
