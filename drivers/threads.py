"""Threads the operating system knows by name: ``top -H``, ``ps -L`` and /proc show them.

CPython before 3.14 leaves every thread with the process's name, so a profile by thread
(``/proc/<pid>/task/<tid>/stat``) cannot tell the Kobuki reader from the telemetry
publisher. ``NamedThread`` is a ``threading.Thread`` that, first thing when it runs, gives
its OS thread the Python name (Linux keeps 15 bytes). Elsewhere it is a plain thread.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
import threading
from collections.abc import Callable
from typing import Final

__all__ = ["OS_NAME_BYTES", "NamedThread", "set_os_thread_name"]

OS_NAME_BYTES: Final = 15
_PR_SET_NAME: Final = 15


def _load_prctl() -> Callable[..., int] | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        prctl: Callable[..., int] = libc.prctl
        return prctl
    except (OSError, AttributeError):
        return None


_PRCTL: Final = _load_prctl()


def set_os_thread_name(name: str) -> bool:
    """Name the calling OS thread (truncated to 15 bytes); False where not supported."""
    if _PRCTL is None:
        return False
    raw = name.encode("utf-8", "replace")[:OS_NAME_BYTES]
    return int(_PRCTL(_PR_SET_NAME, ctypes.c_char_p(raw), 0, 0, 0)) == 0


class NamedThread(threading.Thread):
    """A ``threading.Thread`` whose OS thread carries its name while it runs."""

    def run(self) -> None:
        set_os_thread_name(self.name)
        super().run()
