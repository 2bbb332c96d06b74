"""A simulator's child process: wait for its ready line, end it in bounded time."""

from __future__ import annotations

import selectors
import subprocess
import time

from qbotd.runtime.driver_factory import StartupError

__all__ = ["await_line", "terminate"]


def await_line(proc: subprocess.Popen[str], prefix: str, timeout_s: float, what: str) -> str:
    """The first stdout line of ``proc`` starting with ``prefix``, within ``timeout_s``."""
    if proc.stdout is None:
        raise StartupError(f"{what} has no stdout")
    selector = selectors.DefaultSelector()
    selector.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                raise StartupError(f"{what} exited with status {proc.returncode}")
            if selector.select(timeout=0.2):
                line = proc.stdout.readline()
                if line.startswith(prefix):
                    return line
    finally:
        selector.close()
    raise StartupError(f"{what} not ready within {timeout_s:g} s")


def terminate(proc: subprocess.Popen[str], timeout_s: float = 3.0) -> None:
    """SIGTERM, a bounded wait, then SIGKILL; close the pipes."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=3.0)
    for stream in (proc.stdin, proc.stdout):
        if stream is not None:
            try:
                stream.close()
            except OSError:
                pass
