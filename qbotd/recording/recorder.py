"""Recorder: one Rerun recording per run, its per-tick series sent as columns once a period.

Ticks and events wait in a bounded buffer (the oldest dropped and counted when full) and
reach the stream in one batch per flush period: ``send_columns`` on the ``trajectory_time``
(s) and ``tick`` timelines, one chunk per entity and batch, then a flush to the file. A
killed process therefore loses at most the last ``flush_period_s`` (plus one batch's write,
a few ms). Either the recorder's own thread drains the buffer (``start()``) or the caller
does, on its thread, with ``write()`` (``start(threaded=False)``; the run recordings do).

The slow part of starting, the stream with its sinks and blueprint, is ``open()``: it can
happen before the run, to a provisional file that ``rename()`` moves to the run's name.

A write failure (a full disk: Rerun's "File-writer thread shut down prematurely") ends this
recorder only: ``failure`` keeps it, later records are dropped and counted, and ``close()``
releases the stream and raises RecordingError. What reached the file stays, repairable.
"""

from __future__ import annotations

import datetime
import logging
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import rerun as rr

from qbotd.recording.blueprint import make_blueprint
from qbotd.recording.columns import log_event, log_static, send_ticks
from qbotd.recording.errors import RecordingError
from qbotd.recording.runmeta import log_metadata
from qbotd.recording.sinks import DISCONNECT_TIMEOUT_S, FAILED_DISCONNECT_S, disconnect
from qbotd.runtime.dropqueue import DropOldestQueue
from qbotd.runtime.records import Event, TickRecord

__all__ = ["Recorder", "RecorderCounters"]

logger = logging.getLogger(__name__)

DEFAULT_QUEUE: Final = 8192
DEFAULT_FLUSH_PERIOD_S: Final = 0.5
FLUSH_PERIOD_RANGE_S: Final = (0.05, 5.0)
MAX_BATCH: Final = 1024  # bounds how long one send holds the GIL (about 3 ms)
# Rerun's batcher also flushes on its own clock; every batch is flushed explicitly here, so
# its clock only costs wake-ups (8 a second at the old 0.125 s).
_BATCHER_TICK: Final = datetime.timedelta(seconds=60.0)


@dataclass(frozen=True, slots=True)
class RecorderCounters:
    """written_*: records sent to the stream; dropped: discarded because the queue was full;
    flushes: completed flushes to the sinks."""

    written_ticks: int
    written_events: int
    dropped: int
    flushes: int


class Recorder:
    """Writes one run to ``path`` (.rrd) and optionally streams it to a live viewer.

    path: the .rrd file (overwritten; None: no file, viewer only). viewer_url: a Rerun gRPC
    url such as ``rerun+http://127.0.0.1:9876/proxy`` (None: no viewer). live_url: the
    daemon's own live-view server (qbotd.recording.live), a second gRPC sink. recording_name:
    shown in the viewer. queue_size: bound of the record buffer. flush_period_s: the longest
    time data waits before it reaches the file (the crash loss bound).
    """

    def __init__(
        self,
        path: Path | None,
        *,
        viewer_url: str | None = None,
        live_url: str | None = None,
        recording_name: str | None = None,
        application_id: str = "qbotd",
        queue_size: int = DEFAULT_QUEUE,
        flush_period_s: float = DEFAULT_FLUSH_PERIOD_S,
    ) -> None:
        if path is None and viewer_url is None:
            raise RecordingError("a recorder needs a file path, a viewer url, or both")
        low, high = FLUSH_PERIOD_RANGE_S
        if not low <= flush_period_s <= high:
            raise RecordingError(f"flush_period_s must be within [{low}, {high}] s")
        if queue_size < 1:
            raise RecordingError("queue_size must be at least 1")
        self.path = path
        self._viewer_url = viewer_url
        self._live_url = live_url if live_url != viewer_url else None
        self._name = recording_name
        self._app_id = application_id
        self.flush_period_s = flush_period_s
        # The buffer (qbotd.runtime.dropqueue): the loop thread puts, the writer (below)
        # drains; closed on a failure. The counters are the writer's, the drops the queue's.
        self._queue: DropOldestQueue[TickRecord | Event] = DropOldestQueue(queue_size)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._stream: rr.RecordingStream | None = None
        self._started = False
        self._written_ticks = self._written_events = self._flushes = 0
        self._lost_after_failure = 0  # write()'s items after a failure: the writer's
        # written once by the writer (the recorder thread, write() or close()), read by any
        self.failure: BaseException | None = None

    # -- lifecycle -------------------------------------------------------------------------

    def open(self) -> None:
        """Open the stream and its sinks and send the blueprint (the slow part of a start,
        tens of ms of GIL: do it before the run). Idempotent."""
        if self._stream is not None:
            return
        stream = rr.RecordingStream(
            self._app_id, batcher_config=rr.ChunkBatcherConfig(flush_tick=_BATCHER_TICK)
        )
        sinks: list[rr.FileSink | rr.GrpcSink] = []
        try:
            if self.path is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                sinks.append(rr.FileSink(self.path))
            if self._viewer_url is not None:
                sinks.append(rr.GrpcSink(self._viewer_url))
            if self._live_url is not None:
                sinks.append(rr.GrpcSink(self._live_url))
            stream.set_sinks(*sinks, default_blueprint=make_blueprint())
            stream.flush(timeout_sec=5.0)
        except (RuntimeError, OSError) as exc:  # e.g. no space left for the header
            disconnect(stream)
            self._remove_if_empty()
            raise RecordingError(f"cannot start recording to {self._where()}: {exc}") from exc
        self._stream = stream

    def rename(self, path: Path, *, recording_name: str | None = None) -> None:
        """Move the opened, not yet started file to ``path`` (same file system)."""
        if self._started or self.path is None:
            raise RecordingError("only an opened, not started, file recording can be renamed")
        try:
            self.path.rename(path)
        except OSError as exc:
            raise RecordingError(f"cannot rename {self.path} to {path}: {exc}") from exc
        self.path = path
        self._name = recording_name or self._name

    def start(self, nominal_path_xy: Sequence[tuple[float, float]] | np.ndarray, *,
              threaded: bool = True,
              metadata: Mapping[str, Any] | None = None) -> None:  # fmt: skip
        """Open the sinks unless open(), send the static reference path, and (threaded) start
        the recorder thread; else the caller sends batches with write().

        nominal_path_xy: the whole reference path (N x 2, metres, world frame). metadata:
        what the run used (qbotd.recording.runmeta.run_metadata), stored as ``run/meta``.
        """
        if self._started:
            raise RecordingError("recorder already started")
        reference = np.asarray(nominal_path_xy, dtype=np.float64)
        if reference.ndim != 2 or reference.shape[1] != 2 or not np.isfinite(reference).all():
            raise RecordingError("nominal_path_xy must be a finite N x 2 array of metres")
        self.open()
        stream = self._stream
        assert stream is not None
        try:
            if self._name:
                stream.send_recording_name(self._name)
            log_static(stream, reference)
            if metadata is not None:
                log_metadata(stream, metadata)
        except (RuntimeError, OSError) as exc:
            self._release(stream)
            raise RecordingError(f"cannot start recording to {self._where()}: {exc}") from exc
        self._started = True
        if threaded:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="qbotd-recorder", daemon=True)
            self._thread.start()
        logger.info("recording to %s", self.path or self._viewer_url)

    def close(self, *, timeout_s: float = 10.0) -> None:
        """Write everything buffered, flush, and close the sinks (the file gets its footer).
        Raises RecordingError if writing failed at any point (the stream is released anyway)."""
        stream = self._stream
        if stream is None:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)
            if self._thread.is_alive():
                logger.error("recorder thread did not finish within %.1f s", timeout_s)
        try:
            if self.failure is None:
                while batch := self._take():
                    self._send(stream, batch)
                stream.flush(timeout_sec=timeout_s)
        except (RuntimeError, OSError) as exc:
            self.failure = exc
        finally:
            self._release(stream)
        if self.failure is not None:
            raise RecordingError(f"writing {self._where()} failed: {self.failure}")

    def discard(self) -> None:
        """Close an opened recorder that never started and delete its file."""
        if self._stream is not None:
            disconnect(self._stream, FAILED_DISCONNECT_S)
        self._stream = None
        if self.path is not None:
            self.path.unlink(missing_ok=True)

    @property
    def failed(self) -> bool:
        """Whether writing failed (set by the writer; the run is not fully recorded)."""
        return self.failure is not None

    def _release(self, stream: rr.RecordingStream) -> None:
        # a failed sink has nothing left to write: do not wait long for it to let go
        disconnect(stream, FAILED_DISCONNECT_S if self.failure else DISCONNECT_TIMEOUT_S)
        self._stream = None

    def _where(self) -> str:
        return str(self.path or self._viewer_url)

    def _remove_if_empty(self) -> None:
        try:
            if self.path is not None and self.path.stat().st_size == 0:
                self.path.unlink()
        except OSError:
            pass

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # -- loop side (never blocks, never wakes anyone) --------------------------------------

    def record_tick(self, item: TickRecord | Event) -> None:
        self._queue.put(item)  # after a failure the queue is closed: only counted

    record_event = record_tick

    def counters(self) -> RecorderCounters:
        dropped = self._queue.dropped + self._lost_after_failure
        return RecorderCounters(self._written_ticks, self._written_events, dropped, self._flushes)

    # -- the writer ------------------------------------------------------------------------

    def write(self, items: Sequence[TickRecord | Event]) -> None:
        """Send ``items`` as columns and flush them to the file, on the caller's thread (a
        recorder started with threaded=False). After a failure, items are only counted."""
        stream = self._stream
        if stream is None or not self._started:
            raise RecordingError("write() needs a started recorder")
        if self.failure is not None:
            self._lost_after_failure += len(items)
            return
        try:
            for i in range(0, len(items), MAX_BATCH):
                self._send(stream, items[i : i + MAX_BATCH])
            stream.flush(timeout_sec=2.0)
            self._flushes += 1
        except Exception as exc:  # rerun failures must end recording, not the daemon
            self._fail(exc)

    def _take(self) -> list[TickRecord | Event]:
        return self._queue.drain(MAX_BATCH)

    def _run(self) -> None:
        stream = self._stream
        if stream is None:
            return
        try:
            # one wake, one batch and one flush per period: each send_columns costs about
            # 0.15 ms of CPU whatever its length, and each chunk carries ~1 KB of schema
            while not self._stop.wait(self.flush_period_s):
                while batch := self._take():
                    self._send(stream, batch)
                stream.flush(timeout_sec=2.0)
                self._flushes += 1
        except Exception as exc:  # rerun failures must end recording, not the daemon
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        self.failure = exc  # set once: later records are only counted
        self._queue.close()
        logger.error("recording to %s stopped: %s", self._where(), exc)

    def _send(self, stream: rr.RecordingStream, batch: Sequence[TickRecord | Event]) -> None:
        ticks = [item for item in batch if isinstance(item, TickRecord)]
        if ticks:
            send_ticks(stream, ticks)
            self._written_ticks += len(ticks)
        for item in batch:
            if isinstance(item, Event):
                log_event(stream, item)
                self._written_events += 1
