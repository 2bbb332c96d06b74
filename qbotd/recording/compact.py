"""Compaction of a closed recording: one chunk per entity instead of one per flush.

Where a recording's bytes go (rerun-sdk 0.41, ``rerun rrd stats``, a 27 s run at 100 Hz):
every tick is one row in each of 16 entities (error/*, u/*, gains/*, timing/*, xy/actual,
xy/robot), and each row holds a 16-byte row id, two int64 timelines (trajectory_time in
ns, tick) and its value (a float64 in a list, so 4 more bytes of offsets; Vec2D float32
pairs for the xy ones). Rerun writes a chunk per entity per batch, each an Arrow IPC
message with its own schema (~1.4 KiB, ~0.7 KiB after Rerun's LZ4) and LZ4-compressed
columns: row ids ~6 B, tick ~4 B, trajectory_time ~6.6 B, values ~10-12 B a row.

- 3be07c8: 25-tick batches (0.25 s): the schemas were half the file, ~1300 B a tick.
- While a run records: 50-tick batches (0.5 s), ~870 B a tick; one batch every 2 s
  would be ~550, but a crash would then lose 2 s.
- Compacted (``rerun rrd optimize``, object-store profile): one chunk per entity, the rows
  themselves, ~480 B a tick plus the header (blueprint, reference path: ~60 KB a file),
  ~520 B a tick for 27 s. Float64 values, both timelines and the row ids are what the
  viewer and the readers need (the recorded values equal the telemetry's), and LZ4 is the
  only codec Rerun's file sink offers, so the rest is not for qbotd to cut.

The rewrite runs in a process of its own (Rerun's CLI binary, about 0.2 s of CPU for a
27 s run), when the run has ended, so the loop's GIL never sees it.
"""

from __future__ import annotations

import logging
import subprocess
from pathlib import Path
from typing import Final

from qbotd.recording.errors import RecordingError
from qbotd.recording.repair import has_footer, rerun_cli

__all__ = ["compact_rrd"]

logger = logging.getLogger(__name__)

# Measured (2-core machine): 0.2 s for a 1 min run, 4 to 6 s for a 10 min one. 10 s keeps
# the daemon's shutdown bounded (the recordings close within 15 s) and the buffer far from
# full meanwhile; runs longer than ~15 min stay as written (~870 B a tick).
COMPACT_TIMEOUT_S: Final = 10.0


def compact_rrd(path: Path, *, timeout_s: float = COMPACT_TIMEOUT_S) -> int:
    """Rewrite the complete recording ``path`` in place, compacted; returns its new size.

    The original stays until the compacted copy is complete (footer checked), so a failure,
    a kill on the way, or ``timeout_s`` passing (the child is killed) leaves the original;
    raises RecordingError then.
    """
    tmp = path.with_name(path.name + ".compacting")
    try:
        done = rerun_cli("rrd", "optimize", str(path), "-o", str(tmp), timeout_s=timeout_s)
        if done.returncode != 0 or not has_footer(tmp):
            raise RecordingError(f"cannot compact {path}: {done.stderr.strip()[-300:]}")
        before = path.stat().st_size
        tmp.replace(path)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise RecordingError(f"cannot compact {path}: {exc}") from exc
    finally:
        tmp.unlink(missing_ok=True)
    size = path.stat().st_size
    logger.info("compacted %s: %d -> %d bytes", path, before, size)
    return size
