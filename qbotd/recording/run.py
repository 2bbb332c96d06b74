"""One Rerun recording per run, managed off the loop thread.

:class:`RunRecordings` is a daemon output. The loop hands it every tick and event; a tick
is one append to a bounded buffer under a lock nobody holds for long (no wake-up: the
oldest is dropped and counted when full). Its own thread wakes once per flush period (and
at once on a run's start or end), drains the buffer and writes the batch to the run's
:class:`qbotd.recording.Recorder` as columns, flushed to the file, so a killed daemon loses
at most the last period. While idle it opens the next run's recorder ahead (stream, sinks,
blueprint: tens of ms of GIL) to a provisional file, which a run's start only renames;
when a run ends it closes the file (the footer) and compacts it. At start-up it repairs,
on another thread, the recordings in its directory that killed daemons left footer-less.

Every run either records or says that it does not: when a recorder cannot start or its
writer fails (a full disk), the manager logs an ERROR, reports a ``recording_failed`` event
through ``report`` (the service forwards it to the event log and telemetry), and keeps the
reason in ``state`` (the status) and ``results`` (the summary). The next run gets a new
recorder, so recording resumes once the disk has room again. The loop is never blocked.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Final

import numpy as np

from drivers.threads import NamedThread
from qbotd.config.outputs import RecordingSection
from qbotd.control.modes import Mode
from qbotd.recording import Recorder, RecordingError, compact_rrd, default_recording_path
from qbotd.recording.live import LiveServer
from qbotd.recording.outcome import RecordingState, RunRecording, free_space
from qbotd.recording.paths import pending_path, stale_pending
from qbotd.recording.startup import RepairOnStart
from qbotd.runtime.dropqueue import DropOldestQueue
from qbotd.runtime.records import Event, TickRecord

__all__ = ["RecordingState", "RunRecording", "RunRecordings"]

logger = logging.getLogger(__name__)

_END_KINDS = frozenset({Mode.FINISHED.value, Mode.STOPPED.value, Mode.FAULT.value})
_WAKE_KINDS = _END_KINDS | {Mode.STARTING.value}
FAILED_KIND: Final = "recording_failed"


class RunRecordings:
    """Opens a recorder per run. directory: where files go; path: a fixed file for the next
    run (``qbotd sim --record``); nominal_path: the reference path (N x 2) of the current
    table; viewer_url: also stream to a live viewer; robot_id: for file names; report: called
    (on the manager thread) with a ``recording_failed`` event when a run is not recorded;
    settings: the [recording] section (flush period, buffer bound, compaction, and the live
    view: with ``view`` on, ``live`` is a qbotd.recording.live.LiveServer serving every run
    to viewers as long as this lives; RecordingError if it cannot bind); metadata: what the
    run uses (qbotd.recording.runmeta), asked for at each run's start."""

    def __init__(
        self,
        *,
        directory: Path,
        nominal_path: Callable[[], np.ndarray],
        path: Path | None = None,
        viewer_url: str | None = None,
        robot_id: str = "qbot",
        report: Callable[[Event], None] | None = None,
        settings: RecordingSection | None = None,
        metadata: Callable[[], dict[str, Any]] | None = None,
    ) -> None:
        self._settings = settings or RecordingSection()
        s = self._settings
        # the live view's server: first (a taken port ends the start-up here), closed last
        self.live: LiveServer | None = None
        if s.view:
            self.live = LiveServer(s.view_host, s.view_port, buffer_mb=s.view_buffer_mb)
        self._directory = directory
        self._fixed_path = path
        self._nominal_path = nominal_path
        self._metadata = metadata
        self._viewer_url = viewer_url
        self._robot_id = robot_id
        self._report = report
        # The buffer (qbotd.runtime.dropqueue): the loop puts, the manager drains; its drop
        # count is ``dropped``, read by anyone.
        self._queue: DropOldestQueue[TickRecord | Event] = DropOldestQueue(s.buffer_records)
        self._wake = threading.Event()
        self._stop = threading.Event()
        # The manager thread owns the recorders, the run count and the fields below; other
        # threads only read ``state`` and, after close(), ``results``.
        self._recorder: Recorder | None = None
        self._next: Recorder | None = None  # opened ahead, for the next run
        self._recorder_failed = False  # the current recorder's failure is already reported
        self._ending = False  # the run has ended: its last tick comes, then the close
        self._runs = 0
        self._dropped_at_start = 0
        self._last_t_s = 0.0
        self._state = RecordingState("waiting")
        self.results: list[RunRecording] = []
        self.paths: list[Path] = []
        for stale in stale_pending(self._pending_dir()):
            stale.unlink(missing_ok=True)
        self._repair = RepairOnStart(directory, skip=path)
        self.repaired = self._repair.repaired
        self._thread = NamedThread(target=self._run, name="qbotd-recordings", daemon=True)
        self._thread.start()

    @property
    def dropped(self) -> int:
        """Records dropped from the full buffer since this was made."""
        return self._queue.dropped

    @property
    def state(self) -> RecordingState:
        return dataclasses.replace(self._state, dropped=self.dropped)

    def record_tick(self, rec: TickRecord) -> None:
        """Buffer a tick (never blocks, wakes nobody; the oldest is dropped when full)."""
        self._queue.put(rec)

    def record_event(self, ev: Event) -> None:
        """Buffer an event; run starts and ends wake the manager thread."""
        self._queue.put(ev)
        if ev.kind in _WAKE_KINDS:
            self._wake.set()

    def close(self) -> None:
        """Write what is buffered and close (and compact) the current recording."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=15.0)
        self._repair.close()
        if self.live is not None:
            self.live.close()

    def _pending_dir(self) -> Path:
        return self._fixed_path.parent if self._fixed_path is not None else self._directory

    def _run(self) -> None:
        self._prepare()
        while True:
            stopping = self._stop.is_set()
            self._wake.wait(self._settings.flush_period_s)
            self._wake.clear()
            items = self._queue.drain()
            try:
                self._forward(items)
            except Exception as exc:  # never let one bad run end recording for good
                self._failed(f"the recording manager failed: {exc!r}")
                self._drop_recorder()
            self._check_writer()
            if stopping:
                self._close_recorder()
                if self._next is not None:
                    self._next.discard()
                return
            if self._recorder is None:
                self._prepare()

    def _forward(self, items: list[TickRecord | Event]) -> None:
        """Hand ``items`` to the run they belong to: one write (one flush) per run. A run
        ends after the tick that ended it (its event comes first: that tick holds the run's
        last sample), or at the next drain if none comes (a stop at shutdown)."""
        pending = self._ending  # the end came in the last drain, its tick not yet
        batch: list[TickRecord | Event] = []
        for item in items:
            self._last_t_s = item.t_s
            if isinstance(item, Event) and item.kind == Mode.STARTING.value:
                self._write(batch)
                self._close_recorder()
                self._runs += 1
                self._open_recorder()
            if self._recorder is None:
                continue
            batch.append(item)
            if isinstance(item, Event) and item.kind in _END_KINDS:
                self._ending = True
            elif self._ending and isinstance(item, TickRecord):
                self._write(batch)
                self._close_recorder()
        self._write(batch)
        if pending and self._ending:
            self._close_recorder()

    def _write(self, batch: list[TickRecord | Event]) -> None:
        if batch and self._recorder is not None:
            self._recorder.write(batch)
        batch.clear()

    def _prepare(self) -> None:
        """Open the next run's recorder now, while idle (a failure is retried at the start)."""
        if self._next is not None or self._stop.is_set():
            return
        recorder = self._new_recorder(pending_path(self._pending_dir(), robot_id=self._robot_id))
        try:
            recorder.open()
        except (RecordingError, OSError, RuntimeError) as exc:
            logger.debug("cannot open the next recording ahead: %s", exc)
            return
        self._next = recorder

    def _new_recorder(self, path: Path) -> Recorder:
        s = self._settings
        live_url = self.live.url if self.live is not None else None
        return Recorder(path, viewer_url=self._viewer_url, live_url=live_url,
                        recording_name=path.stem, queue_size=1,
                        flush_period_s=s.flush_period_s)  # fmt: skip

    def _open_recorder(self) -> None:
        path = self._fixed_path or default_recording_path(self._directory, robot_id=self._robot_id)
        if self._fixed_path is not None and self._runs > 1:
            # a fixed --record path names the first run; later runs get -2, -3, ...
            path = path.with_name(f"{path.stem}-{self._runs}{path.suffix}")
        recorder, self._next = self._next, None
        try:
            if recorder is not None:
                try:
                    recorder.rename(path, recording_name=path.stem)
                except RecordingError as exc:
                    logger.warning("%s; opening %s afresh", exc, path)
                    recorder.discard()
                    recorder = None
            recorder = recorder or self._new_recorder(path)
            recorder.start(self._nominal_path(), threaded=False,
                           metadata=self._metadata() if self._metadata else None)  # fmt: skip
        except (RecordingError, OSError, RuntimeError) as exc:
            reason = (
                str(exc) if isinstance(exc, RecordingError) else f"cannot record to {path}: {exc}"
            )
            self._failed(reason + free_space(path), path)
            self.results.append(RunRecording(None, self._state.error))
            return
        self._recorder = recorder
        self._recorder_failed = False
        self._dropped_at_start = self.dropped
        self.paths.append(path)
        self._state = RecordingState("recording", str(path))

    def _check_writer(self) -> None:
        """Report a writer that failed mid-run as soon as it is seen (within one period)."""
        recorder = self._recorder
        if recorder is not None and recorder.failed and not self._recorder_failed:
            self._recorder_failed = True
            path = recorder.path
            self._failed(
                f"writing {path} failed: {recorder.failure}{free_space(path)}; the rest of "
                f"run {self._runs} is not recorded (what was written is kept: repair it with "
                f"python -m qbotd.recording repair {path})",
                path,
            )

    def _failed(self, reason: str, path: Path | None = None) -> None:
        message = f"run {self._runs} is not recorded: {reason}"
        logger.error("%s", message)
        self._state = RecordingState("failed", None if path is None else str(path), message)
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
        recorder, self._ending = self._recorder, False
        if recorder is None:
            return
        self._recorder = None
        dropped = self.dropped - self._dropped_at_start
        if dropped:
            logger.warning("run %d: %d records lost to a full buffer", self._runs, dropped)
        try:
            recorder.close()
        except RecordingError as exc:
            if not self._recorder_failed:
                self._failed(f"{exc}{free_space(recorder.path)}", recorder.path)
            self.results.append(RunRecording(None, self._state.error or str(exc), dropped))
            return
        path = recorder.path
        assert path is not None  # the manager's recorders always write a file
        if self._settings.compact:
            try:
                compact_rrd(path)
            except RecordingError as exc:  # the file is complete, only larger
                logger.warning("%s; the recording is kept as written", exc)
        self.results.append(RunRecording(path, None, dropped))
        self._state = RecordingState("recorded", str(path))
        logger.info("recording complete: %s", path)
