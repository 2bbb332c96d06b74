"""Compaction of a closed recording: one chunk per entity instead of one per flush.

While a run records, each flush period's batch is one chunk per entity, and every chunk
carries its own Arrow schema (about 1 KB compressed, 19 entities): at 100 Hz and 0.5 s that
is ~850 B a tick. ``rerun rrd optimize`` merges them into few large chunks (~480 B a tick,
the data itself: row ids, two timelines, a float64 or two float32 pairs per entity), in a
process of its own (about 0.2 s of CPU for a 27 s run), so the loop's GIL never sees it.
"""

from __future__ import annotations

import logging
from pathlib import Path

from qbotd.recording.errors import RecordingError
from qbotd.recording.repair import has_footer, rerun_cli

__all__ = ["compact_rrd"]

logger = logging.getLogger(__name__)


def compact_rrd(path: Path) -> int:
    """Rewrite the complete recording ``path`` in place, compacted; returns its new size.

    The original stays until the compacted copy is complete (footer checked), so a failure
    or a kill on the way leaves the original; raises RecordingError then.
    """
    tmp = path.with_name(path.name + ".compacting")
    try:
        done = rerun_cli("rrd", "optimize", str(path), "-o", str(tmp))
        if done.returncode != 0 or not has_footer(tmp):
            raise RecordingError(f"cannot compact {path}: {done.stderr.strip()[-300:]}")
        before = path.stat().st_size
        tmp.replace(path)
    except OSError as exc:
        raise RecordingError(f"cannot compact {path}: {exc}") from exc
    finally:
        tmp.unlink(missing_ok=True)
    size = path.stat().st_size
    logger.info("compacted %s: %d -> %d bytes", path, before, size)
    return size
