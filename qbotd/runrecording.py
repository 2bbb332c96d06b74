"""One Rerun recording per run, managed off the loop thread.

:class:`RunRecordings` is a daemon output: the loop hands it every tick and event without
blocking; its own thread opens a new :class:`qbotd.recording.Recorder` when a run starts
(the ``starting`` event), forwards the run's ticks and events to it, and closes it (so the
file gets its footer) when the run ends. At start-up it repairs, on another thread, the
recordings in its directory that earlier (killed) daemons left without a footer.

Every run either records or says that it does not: when a recorder cannot start or its
writer fails (a full disk), the manager logs an ERROR, reports a ``recording_failed`` event
through ``report`` (the service forwards it to the event log and telemetry), and keeps the
reason in ``state`` (the status) and ``results`` (the summary). The next run gets a new
recorder, so recording resumes once the disk has room again. The loop is never blocked.
"""

from __future__ import annotations

import collections
import logging
import shutil
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from qbotd.modes import Mode
from qbotd.recording import (
    Recorder,
    RecordingError,
    RepairError,
    default_recording_path,
    has_footer,
    repair_rrd,
)
from qbotd.records import Event, TickRecord

__all__ = ["RecordingState", "RunRecording", "RunRecordings"]

logger = logging.getLogger(__name__)

_END_KINDS = frozenset({Mode.FINISHED.value, Mode.STOPPED.value, Mode.FAULT.value})
_QUEUE = 16384
# A recording being written (by another daemon sharing the directory) changes at least
# every 0.25 s; a footer-less file quiet for this long was left by a killed process.
_QUIET_S: Final = 2.0
FAILED_KIND: Final = "recording_failed"


@dataclass(frozen=True, slots=True)
class RecordingState:
    """What the recordings are doing, for the status.

    state: "waiting" (no run yet), "recording", "recorded" (the last run's file is complete),
    "failed" (the current or last run is not, or not fully, recorded); path: that run's
    file; error: why it failed (None otherwise).
    """

    state: str
    path: str | None = None
    error: str | None = None

    def to_dict(self) -> dict[str, str | None]:
        return {"state": self.state, "path": self.path, "error": self.error}


@dataclass(frozen=True, slots=True)
class RunRecording:
    """One run's outcome: its complete file (None if it has none) or why not."""

    path: Path | None
    error: str | None


class RunRecordings:
    """Opens a recorder per run. directory: where files go; path: a fixed file for the next
    run (``qbotd sim --record``); nominal_path: the reference path (N x 2) of the current
    table; viewer_url: also stream to a live viewer; robot_id: for file names; report: called
    (on the manager thread) with a ``recording_failed`` event when a run is not recorded."""

    def __init__(
        self,
        *,
        directory: Path,
        nominal_path: Callable[[], np.ndarray],
        path: Path | None = None,
        viewer_url: str | None = None,
        robot_id: str = "qbot",
        report: Callable[[Event], None] | None = None,
    ) -> None:
        self._directory = directory
        self._fixed_path = path
        self._nominal_path = nominal_path
        self._viewer_url = viewer_url
        self._robot_id = robot_id
        self._queue: collections.deque[TickRecord | Event] = collections.deque(maxlen=_QUEUE)
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._report = report
        # The manager thread owns the recorder, the run count and the fields below; other
        # threads only read ``state`` (one reference, replaced whole) and, after close(),
        # ``results``.
        self._recorder: Recorder | None = None
        self._recorder_failed = False  # the current recorder's failure is already reported
        self._runs = 0
        self._last_t_s = 0.0
        self.state = RecordingState("waiting")
        self.results: list[RunRecording] = []
        self.paths: list[Path] = []
        self.dropped = 0
        self.repaired: list[Path] = []
        self._repair_thread: threading.Thread | None = None
        cut_short = self._footerless()
        if cut_short:
            self._repair_thread = threading.Thread(
                target=self._repair, args=(cut_short,), name="qbotd-repair", daemon=True
            )
            self._repair_thread.start()
        self._thread = threading.Thread(target=self._run, name="qbotd-recordings", daemon=True)
        self._thread.start()

    def record_tick(self, rec: TickRecord) -> None:
        """Queue a tick (never blocks; the oldest is dropped and counted when full)."""
        self._put(rec)

    def record_event(self, ev: Event) -> None:
        """Queue an event; run starts and ends wake the manager thread."""
        self._put(ev)
        self._wake.set()

    def _put(self, item: TickRecord | Event) -> None:
        with self._lock:
            if len(self._queue) == self._queue.maxlen:
                self.dropped += 1
            self._queue.append(item)

    def close(self) -> None:
        """Forward what is queued and close the current recording."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=15.0)
        if self._repair_thread is not None:
            self._repair_thread.join(timeout=5.0)

    def _footerless(self) -> list[Path]:
        try:
            found = sorted(self._directory.glob("*.rrd"))
        except OSError as exc:
            logger.warning("cannot look for cut-short recordings in %s: %s", self._directory, exc)
            return []
        return [p for p in found if p != self._fixed_path and not has_footer(p)]

    def _repair(self, paths: list[Path]) -> None:
        try:
            mtimes = {p: p.stat().st_mtime for p in paths}
        except OSError:
            return
        quiet_in = _QUIET_S - (time.time() - max(mtimes.values()))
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

    def _run(self) -> None:
        while True:
            stopping = self._stop.is_set()
            self._wake.wait(0.05)
            self._wake.clear()
            with self._lock:
                items = list(self._queue)
                self._queue.clear()
            for item in items:
                try:
                    self._handle(item)
                except Exception as exc:  # never let one bad run end recording for good
                    self._failed(f"the recording manager failed: {exc!r}")
                    self._drop_recorder()
            self._check_writer()
            if stopping:
                self._close_recorder()
                return

    def _handle(self, item: TickRecord | Event) -> None:
        self._last_t_s = item.t_s
        if isinstance(item, Event) and item.kind == Mode.STARTING.value:
            self._close_recorder()
            self._runs += 1
            self._open_recorder()
        recorder = self._recorder
        if recorder is None:
            return
        if isinstance(item, Event):
            recorder.record_event(item)
            if item.kind in _END_KINDS:
                self._close_recorder()
        else:
            recorder.record_tick(item)

    def _open_recorder(self) -> None:
        path = self._fixed_path or default_recording_path(self._directory, robot_id=self._robot_id)
        if self._fixed_path is not None and self._runs > 1:
            # a fixed --record path names the first run; later runs get -2, -3, ...
            path = path.with_name(f"{path.stem}-{self._runs}{path.suffix}")
        try:
            recorder = Recorder(path, viewer_url=self._viewer_url, recording_name=path.stem)
            recorder.start(self._nominal_path())
        except (RecordingError, OSError, RuntimeError) as exc:
            reason = (
                str(exc) if isinstance(exc, RecordingError) else f"cannot record to {path}: {exc}"
            )
            self._failed(reason + _free_space(path), path)
            self.results.append(RunRecording(None, self.state.error))
            return
        self._recorder = recorder
        self._recorder_failed = False
        self.paths.append(path)
        self.state = RecordingState("recording", str(path))

    def _check_writer(self) -> None:
        """Report a writer that failed mid-run as soon as it is seen (within ~50 ms)."""
        recorder = self._recorder
        if recorder is not None and recorder.failed and not self._recorder_failed:
            self._recorder_failed = True
            path = recorder.path
            self._failed(
                f"writing {path} failed: {recorder.failure}{_free_space(path)}; the rest of "
                f"run {self._runs} is not recorded (what was written is kept: repair it with "
                f"python -m qbotd.recording repair {path})",
                path,
            )

    def _failed(self, reason: str, path: Path | None = None) -> None:
        message = f"run {self._runs} is not recorded: {reason}"
        logger.error("%s", message)
        self.state = RecordingState("failed", None if path is None else str(path), message)
        if self._report is not None:
            self._report(Event(FAILED_KIND, time.monotonic(), message, self._last_t_s))

    def _drop_recorder(self) -> None:
        recorder, self._recorder = self._recorder, None
        if recorder is not None:
            try:
                recorder.close(timeout_s=2.0)
            except Exception as exc:  # already reported; only release the stream
                logger.debug("closing a failed recorder: %s", exc)

    def _close_recorder(self) -> None:
        recorder = self._recorder
        if recorder is None:
            return
        self._recorder = None
        try:
            recorder.close()
        except RecordingError as exc:
            if not self._recorder_failed:
                self._failed(f"{exc}{_free_space(recorder.path)}", recorder.path)
            self.results.append(RunRecording(None, self.state.error or str(exc)))
            return
        self.results.append(RunRecording(recorder.path, None))
        self.state = RecordingState("recorded", str(recorder.path))
        logger.info("recording complete: %s", recorder.path)


def _free_space(path: Path | None) -> str:
    """`` (N bytes free on its file system)``, for error messages; empty if unknown."""
    if path is None:
        return ""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        return ""
    return f" ({free} bytes free on its file system)"
