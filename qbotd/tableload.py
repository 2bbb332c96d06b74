"""Loading a gain table for a command: never from anything but a regular file, never unbounded.

A table named in a ``load`` or ``start`` command is a path an operator typed; it may be a
FIFO, a device or a file on a stuck network mount. The path is checked with ``stat`` first
(only regular files are opened), and the load runs on its own daemon thread that the caller
waits for with a deadline: a load that hangs anyway costs one parked thread, never the
command channel, and no new load starts while one is still parked.
"""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

from gains import GainsError, GainTable
from qbotd.tables import BUILTIN_PREFIX, open_table, resolve_table

__all__ = ["TableLoadError", "TableLoader"]


class TableLoadError(ValueError):
    """The table cannot be loaded; the message says why, in one line."""


def check_regular_file(spec: str, base_dir: Path) -> None:
    """Raise TableLoadError unless ``spec`` names an existing regular file."""
    if spec.startswith(BUILTIN_PREFIX):
        return
    path = resolve_table(spec, base_dir)
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise TableLoadError(f"cannot read the table {path}: {exc.strerror}") from None
    if not stat.S_ISREG(mode):
        kind = (
            "a FIFO"
            if stat.S_ISFIFO(mode)
            else "a directory"
            if stat.S_ISDIR(mode)
            else ("a device or socket")
        )
        raise TableLoadError(f"the table {path} is {kind}, not a regular file; not opened")


class TableLoader:
    """Loads tables on a worker thread with a bounded wait (one load at a time).

    Owner: ``_busy`` is guarded by ``_lock``; a worker clears it when its load ends, even
    one whose caller stopped waiting.
    """

    def __init__(self, base_dir: Path) -> None:
        self._base_dir = base_dir
        self._lock = threading.Lock()
        self._busy: str | None = None

    def load(self, spec: str, timeout_s: float) -> GainTable:
        """The table ``spec`` names, loaded within ``timeout_s``; raises TableLoadError."""
        check_regular_file(spec, self._base_dir)
        with self._lock:
            if self._busy is not None:
                raise TableLoadError(f"the load of {self._busy} has not ended yet; try later")
            self._busy = spec
        result: list[GainTable | BaseException] = []

        def work() -> None:
            try:
                result.append(open_table(spec, self._base_dir))
            except (GainsError, OSError, ValueError) as exc:
                result.append(exc)
            finally:
                with self._lock:
                    self._busy = None

        worker = threading.Thread(target=work, name="qbotd-table-load", daemon=True)
        worker.start()
        worker.join(max(timeout_s, 0.0))
        if not result:
            raise TableLoadError(f"loading the table {spec} took over {timeout_s:g} s; not applied")
        value = result[0]
        if isinstance(value, BaseException):
            raise TableLoadError(str(value)) from None
        return value
