"""Recorder: one Rerun recording per run, written from its own thread, flushed twice a second.

The loop calls record_tick/record_event, which only append to a bounded queue (oldest dropped
and counted when full). The recorder thread sends ticks in column batches (rr.send_columns)
on the ``trajectory_time`` (s) and ``tick`` timelines and flushes the stream to the file at
least every flush_interval_s, so a killed process loses at most about that much data.

A write failure (a full disk: Rerun's file writer stops with "File-writer thread shut down
prematurely") ends this recorder only: the thread keeps the error in ``failure``, later
records are dropped and counted, and ``close()`` releases the stream and raises
RecordingError. What reached the file before the failure stays there, repairable.
"""

from __future__ import annotations

import collections
import datetime
import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
import rerun as rr

from qbotd.recording.blueprint import make_blueprint
from qbotd.recording.columns import log_event, log_static, send_ticks
from qbotd.recording.errors import RecordingError
from qbotd.records import Event, TickRecord

__all__ = ["Recorder", "RecorderCounters", "default_recording_path"]

logger = logging.getLogger(__name__)

DEFAULT_QUEUE: Final = 8192
DEFAULT_FLUSH_INTERVAL_S: Final = 0.25
MAX_BATCH: Final = 256  # bounds how long one batch holds the GIL
DISCONNECT_TIMEOUT_S: Final = 5.0  # a healthy stream closes in well under 0.1 s
FAILED_DISCONNECT_S: Final = 0.5  # a failed one at once, or never (then it is abandoned)


def default_recording_path(directory: Path, *, robot_id: str = "qbot") -> Path:
    """``<directory>/qbotd-<robot>-<UTC date-time, ms>.rrd``, made unique with a ``-N`` suffix."""
    now = datetime.datetime.now(datetime.UTC)
    stamp = now.strftime("%Y%m%dT%H%M%S") + f".{now.microsecond // 1000:03d}"
    path = directory / f"qbotd-{robot_id}-{stamp}.rrd"
    return _unused(path)


def _unused(path: Path) -> Path:
    """``path``, or ``path`` with the first ``-N`` suffix that names no existing file."""
    candidate, n = path, 1
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
    return candidate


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
    url such as ``rerun+http://127.0.0.1:9876/proxy`` (None: no viewer). recording_name:
    shown in the viewer. queue_size: bound of the record queue. flush_interval_s: the
    longest time data waits before it reaches the file (crash loss bound).
    """

    def __init__(
        self,
        path: Path | None,
        *,
        viewer_url: str | None = None,
        recording_name: str | None = None,
        application_id: str = "qbotd",
        queue_size: int = DEFAULT_QUEUE,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
    ) -> None:
        if path is None and viewer_url is None:
            raise RecordingError("a recorder needs a file path, a viewer url, or both")
        if not 0.01 <= flush_interval_s <= 0.5:
            raise RecordingError("flush_interval_s must be within [0.01, 0.5] s")
        self.path = path
        self._viewer_url = viewer_url
        self._name = recording_name
        self._app_id = application_id
        self._flush_interval_s = flush_interval_s
        self._queue: collections.deque[TickRecord | Event] = collections.deque(maxlen=queue_size)
        self._qlock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._stream: rr.RecordingStream | None = None
        self._written_ticks = self._written_events = self._dropped = self._flushes = 0
        # written once by the recorder thread (or close()), read by any thread
        self.failure: BaseException | None = None

    # -- lifecycle -------------------------------------------------------------------------

    def start(self, nominal_path_xy: Sequence[tuple[float, float]] | np.ndarray) -> None:
        """Open the sinks, send the blueprint and the static reference path, start the thread.

        nominal_path_xy: the whole reference path (N x 2, metres, world frame).
        """
        if self._stream is not None:
            raise RecordingError("recorder already started")
        reference = np.asarray(nominal_path_xy, dtype=np.float64)
        if reference.ndim != 2 or reference.shape[1] != 2 or not np.isfinite(reference).all():
            raise RecordingError("nominal_path_xy must be a finite N x 2 array of metres")
        stream = rr.RecordingStream(
            self._app_id,
            batcher_config=rr.ChunkBatcherConfig(
                flush_tick=datetime.timedelta(seconds=self._flush_interval_s / 2)
            ),
        )
        sinks: list[rr.FileSink | rr.GrpcSink] = []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(self.path))
        if self._viewer_url is not None:
            sinks.append(rr.GrpcSink(self._viewer_url))
        try:
            stream.set_sinks(*sinks, default_blueprint=make_blueprint())
            if self._name:
                stream.send_recording_name(self._name)
            log_static(stream, reference)
            stream.flush(timeout_sec=5.0)
        except (RuntimeError, OSError) as exc:  # e.g. no space left for the header
            _disconnect(stream)
            self._remove_if_empty()
            raise RecordingError(f"cannot start recording to {self._where()}: {exc}") from exc
        self._stream = stream
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="qbotd-recorder", daemon=True)
        self._thread.start()
        logger.info("recording to %s", self.path or self._viewer_url)

    def close(self, *, timeout_s: float = 10.0) -> None:
        """Write everything queued, flush, and close the sinks (the file gets its footer).

        Raises RecordingError if writing failed at any point (the stream is released anyway).
        """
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
                self._drain(stream)
                stream.flush(timeout_sec=timeout_s)
        except (RuntimeError, OSError) as exc:
            self.failure = exc
        finally:
            # a failed sink has nothing left to write: do not wait long for it to let go
            _disconnect(stream, FAILED_DISCONNECT_S if self.failure else DISCONNECT_TIMEOUT_S)
            self._stream = None
        if self.failure is not None:
            raise RecordingError(f"writing {self._where()} failed: {self.failure}")

    @property
    def failed(self) -> bool:
        """Whether writing failed (set by the recorder thread; the run is not fully recorded)."""
        return self.failure is not None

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

    # -- loop side (never blocks) ----------------------------------------------------------

    def record_tick(self, rec: TickRecord) -> None:
        self._put(rec)

    def record_event(self, ev: Event) -> None:
        self._put(ev)

    def _put(self, item: TickRecord | Event) -> None:
        with self._qlock:
            if self.failure is not None:  # nothing more reaches the file
                self._dropped += 1
                return
            if len(self._queue) == self._queue.maxlen:
                self._dropped += 1
            self._queue.append(item)
        # No wake-up per record: the thread batches on its own clock, which keeps the
        # per-tick cost (and GIL churn) on the loop side to an append.

    def counters(self) -> RecorderCounters:
        return RecorderCounters(
            self._written_ticks, self._written_events, self._dropped, self._flushes
        )

    # -- recorder thread -------------------------------------------------------------------

    def _take(self) -> list[TickRecord | Event]:
        with self._qlock:
            n = min(len(self._queue), MAX_BATCH)
            batch = [self._queue.popleft() for _ in range(n)]
            return batch

    def _run(self) -> None:
        stream = self._stream
        if stream is None:
            return
        next_flush = time.monotonic() + self._flush_interval_s
        try:
            while not self._stop.is_set():
                # One drain per flush: each send_columns costs about 2 ms of CPU whatever
                # its length, so batching 25 ticks instead of 6 cut this thread 4-fold.
                self._stop.wait(self._flush_interval_s)
                self._drain(stream)
                if time.monotonic() >= next_flush:
                    stream.flush(timeout_sec=2.0)
                    self._flushes += 1
                    next_flush = time.monotonic() + self._flush_interval_s
        except Exception as exc:  # rerun failures must end recording, not the daemon
            self.failure = exc
            logger.error("recording to %s stopped: %s", self._where(), exc)

    def _drain(self, stream: rr.RecordingStream) -> None:
        while batch := self._take():
            ticks = [item for item in batch if isinstance(item, TickRecord)]
            if ticks:
                send_ticks(stream, ticks)
                self._written_ticks += len(ticks)
            for item in batch:
                if isinstance(item, Event):
                    log_event(stream, item)
                    self._written_events += 1


def _disconnect(stream: rr.RecordingStream, timeout_s: float = DISCONNECT_TIMEOUT_S) -> None:
    """Close the stream's sinks, waiting at most ``timeout_s``.

    Rerun's disconnect flushes the old sinks without a time limit, and a file sink whose
    writer failed (a full disk) can leave that flush waiting for good; it then runs on in a
    thread of its own, abandoned, so the caller (the recordings manager) goes on.
    """

    def run() -> None:
        try:
            stream.disconnect()
        except (RuntimeError, OSError) as exc:
            logger.debug("disconnecting a recording stream: %s", exc)

    closer = threading.Thread(target=run, name="qbotd-recorder-close", daemon=True)
    closer.start()
    closer.join(timeout_s)
    if closer.is_alive():
        logger.warning("a recording stream did not close within %.1f s; abandoned", timeout_s)
        # Rerun's own at-exit shutdown would wait for that stream too and hang the exit;
        # qbotd closes every healthy recording itself before it exits, so drop the hook.
        rr.unregister_shutdown()
