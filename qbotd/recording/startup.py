"""The repair, at a daemon's start, of the recordings that killed daemons left footer-less."""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Final

from qbotd.recording.errors import RepairError
from qbotd.recording.recorder import FLUSH_PERIOD_RANGE_S
from qbotd.recording.repair import has_footer, repair_rrd

__all__ = ["QUIET_S", "RepairOnStart"]

logger = logging.getLogger(__name__)

# A recording being written (by another daemon sharing the directory) changes at least once
# per flush period (at most 5 s); a footer-less file quiet for this long was left by a
# killed process.
QUIET_S: Final = 2 * FLUSH_PERIOD_RANGE_S[1] + 1.0


class RepairOnStart:
    """Repairs, on a thread of its own (``qbotd-repair``), every footer-less .rrd in
    ``directory`` but ``skip``, once quiet; ``repaired`` lists what it repaired."""

    def __init__(self, directory: Path, *, skip: Path | None = None) -> None:
        self.repaired: list[Path] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        try:
            found = sorted(directory.glob("*.rrd"))
        except OSError as exc:
            logger.warning("cannot look for cut-short recordings in %s: %s", directory, exc)
            return
        cut_short = [p for p in found if p != skip and not has_footer(p)]
        if cut_short:
            self._thread = threading.Thread(
                target=self._repair, args=(cut_short,), name="qbotd-repair", daemon=True
            )
            self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _repair(self, paths: list[Path]) -> None:
        try:
            mtimes = {p: p.stat().st_mtime for p in paths}
        except OSError:
            return
        quiet_in = QUIET_S - (time.time() - max(mtimes.values()))
        if quiet_in > 0.0 and self._stop.wait(quiet_in):
            return
        for path in paths:
            if self._stop.is_set():
                return
            try:
                if path.stat().st_mtime != mtimes[path] or has_footer(path):
                    continue  # still being written elsewhere, or closed meanwhile
                repair_rrd(path)
            except (RepairError, OSError) as exc:
                logger.warning("cannot repair the cut-short recording %s: %s", path, exc)
                continue
            self.repaired.append(path)
            logger.info(
                "repaired the cut-short recording %s of an earlier run (original kept as %s)",
                path, path.with_name(path.name + ".truncated"),
            )  # fmt: skip
