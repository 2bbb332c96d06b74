"""A real viewer for the live-view tests: the rerun CLI connected to a server, saving what it
receives to an .rrd (``rerun --connect URL --save FILE``; its own server on loopback)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import rerun.chunk

from tests.recording.support import wait_until


class Viewer:
    """``rerun --bind 127.0.0.1 --connect url --save path`` in a child process."""

    def __init__(self, url: str, path: Path) -> None:
        self.path = path
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "rerun", "--bind", "127.0.0.1", "--connect", url,
             "--save", str(path)],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip

    def ticks(self, entity: str = "/error/ex") -> list[int]:
        """The tick numbers of ``entity`` received so far (the file may be mid-write)."""
        return read_ticks(self.path, entity)

    def wait_for(self, count: int, timeout_s: float, entity: str = "/error/ex") -> bool:
        return wait_until(lambda: len(set(self.ticks(entity))) >= count, timeout_s, 0.1)

    def wait_exit(self, timeout_s: float = 40.0) -> int:
        """Its exit status: it saves and exits when the server's stream ends (it notices
        within about 8 s, measured: it retries the connection first)."""
        try:
            return self.proc.wait(timeout=timeout_s)
        finally:
            self.kill()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10.0)
        if self.proc.stderr is not None:
            self.proc.stderr.close()


def read_ticks(path: Path, entity: str = "/error/ex") -> list[int]:
    """Tick numbers of ``entity`` in ``path``; what can be read of a file being written."""
    seqs: list[int] = []
    if not path.is_file():
        return seqs
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # no footer yet
            for chunk in rerun.chunk.RrdReader(path).stream():
                if "tick" in chunk.timeline_names and str(chunk.entity_path) == entity:
                    seqs.extend(chunk.to_record_batch().column("tick").to_pylist())
    except (RuntimeError, OSError, ValueError):
        pass  # cut mid-chunk: what was read so far
    return seqs


def entities(path: Path) -> set[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {str(chunk.entity_path) for chunk in rerun.chunk.RrdReader(path).stream()}
