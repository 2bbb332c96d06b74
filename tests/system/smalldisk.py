"""A recording directory whose writes really fail, for the full-disk tests.

``TmpfsDisk``: an 8 MiB tmpfs mounted for the test (needs root and mount permission);
``fill`` leaves ``headroom`` bytes free, ``free`` deletes the filler. ``FsizeDisk``: where
mount is not permitted, a plain directory plus RLIMIT_FSIZE set on the writing process from
outside (prlimit): every file it grows past the limit fails with EFBIG (CPython ignores
SIGXFSZ), ``free`` lifts the limit. Both make Rerun's file writer fail the way a full disk does.
"""

from __future__ import annotations

import errno
import os
import resource
import subprocess
from pathlib import Path
from typing import Final

SIZE: Final = 8 * 1024 * 1024


class TmpfsDisk:
    """A small tmpfs at ``path``; unmounted (lazily, so a process still using it cannot
    keep it busy) by ``close``."""

    kind: Final = "tmpfs"

    def __init__(self, path: Path, *, headroom: int) -> None:
        path.mkdir(parents=True, exist_ok=True)
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={SIZE}", "tmpfs", str(path)],
            capture_output=True, text=True, timeout=10, check=False,
        )  # fmt: skip
        if done.returncode != 0:
            raise PermissionError(f"cannot mount a tmpfs: {(done.stderr or done.stdout).strip()}")
        self.path = path
        self.headroom = headroom
        self._filler = path / "filler"

    def fill(self, _pid: int) -> None:
        """Fill the file system, then give back ``headroom`` bytes."""
        chunk = b"\0" * 4096
        with open(self._filler, "wb", buffering=0) as f:
            try:
                for _ in range(2 * SIZE // len(chunk)):  # bounded: twice the size
                    f.write(chunk)
            except OSError as exc:
                if exc.errno != errno.ENOSPC:
                    raise
            f.truncate(max(0, f.tell() - self.headroom))

    def free(self, _pid: int) -> None:
        self._filler.unlink(missing_ok=True)

    def close(self) -> None:
        subprocess.run(["umount", "-l", str(self.path)], capture_output=True, timeout=10)


class FsizeDisk:
    """A plain directory; ``fill`` limits the writer's file size to ``headroom`` bytes."""

    kind: Final = "fsize"

    def __init__(self, path: Path, *, headroom: int) -> None:
        path.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.headroom = headroom

    def fill(self, pid: int) -> None:
        hard = resource.prlimit(pid, resource.RLIMIT_FSIZE)[1]
        resource.prlimit(pid, resource.RLIMIT_FSIZE, (self.headroom, hard))

    def free(self, pid: int) -> None:
        hard = resource.prlimit(pid, resource.RLIMIT_FSIZE)[1]
        resource.prlimit(pid, resource.RLIMIT_FSIZE, (hard, hard))

    def close(self) -> None:
        """Nothing to undo (the limit dies with the process)."""


def open_disk(kind: str, path: Path, *, headroom: int) -> TmpfsDisk | FsizeDisk:
    """The disk of ``kind``; raises PermissionError when a tmpfs cannot be mounted here."""
    if kind == "tmpfs":
        if os.geteuid() != 0:
            raise PermissionError("mounting a tmpfs needs root")
        return TmpfsDisk(path, headroom=headroom)
    return FsizeDisk(path, headroom=headroom)
