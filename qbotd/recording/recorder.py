"""Recorder: one Rerun recording per run, written from its own thread, flushed twice a second.

The loop calls record_tick/record_event, which only append to a bounded queue (oldest dropped
and counted when full). The recorder thread sends ticks in column batches (rr.send_columns)
on the ``trajectory_time`` (s) and ``tick`` timelines and flushes the stream to the file at
least every flush_interval_s, so a killed process loses at most about that much data.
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

from qbotd.recording.blueprint import TIMELINE, make_blueprint
from qbotd.recording.errors import RecordingError
from qbotd.records import Event, TickRecord

__all__ = ["Recorder", "RecorderCounters", "default_recording_path"]

logger = logging.getLogger(__name__)

DEFAULT_QUEUE: Final = 8192
DEFAULT_FLUSH_INTERVAL_S: Final = 0.25
MAX_BATCH: Final = 256  # bounds how long one batch holds the GIL
GAIN_NAMES: Final = ("k_v_x", "k_v_y", "k_v_theta", "k_omega_x", "k_omega_y", "k_omega_theta")
_FAULT_KINDS: Final = frozenset({"fault", "estop", "error", "overrun", "pose_lost"})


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
        stream.set_sinks(*sinks, default_blueprint=make_blueprint())
        if self._name:
            stream.send_recording_name(self._name)
        self._log_static(stream, reference)
        stream.flush(timeout_sec=5.0)
        self._stream = stream
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="qbotd-recorder", daemon=True)
        self._thread.start()
        logger.info("recording to %s", self.path or self._viewer_url)

    def close(self, *, timeout_s: float = 10.0) -> None:
        """Write everything queued, flush, and close the sinks (the file gets its footer)."""
        if self._stream is None:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)
            if self._thread.is_alive():
                logger.error("recorder thread did not finish within %.1f s", timeout_s)
        self._drain(self._stream)
        self._stream.flush(timeout_sec=timeout_s)
        self._stream.disconnect()
        self._stream = None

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
            logger.exception("recorder stopped after an error")

    def _drain(self, stream: rr.RecordingStream) -> None:
        while batch := self._take():
            ticks = [item for item in batch if isinstance(item, TickRecord)]
            if ticks:
                _send_ticks(stream, ticks)
                self._written_ticks += len(ticks)
            for item in batch:
                if isinstance(item, Event):
                    _log_event(stream, item)
                    self._written_events += 1

    @staticmethod
    def _log_static(stream: rr.RecordingStream, reference: np.ndarray) -> None:
        stream.log("xy/reference", rr.LineStrips2D([reference], colors=[(120, 120, 120)],
                                                   radii=[0.004]), static=True)  # fmt: skip
        stream.log("xy/actual", rr.Points2D.from_fields(colors=[(30, 120, 230)], radii=[0.005]),
                   static=True)  # fmt: skip
        for name in ("ex", "ey", "etheta"):
            stream.log(f"error/{name}", rr.SeriesLines(names=[name]), static=True)
        for name in ("v", "omega"):
            stream.log(f"u/{name}", rr.SeriesLines(names=[name]), static=True)
        for name in GAIN_NAMES:
            stream.log(f"gains/{name}", rr.SeriesLines(names=[name]), static=True)
        for name in ("pose_age_s", "lateness_s", "compute_s"):
            stream.log(f"timing/{name}", rr.SeriesLines(names=[name]), static=True)


def _send_ticks(stream: rr.RecordingStream, ticks: list[TickRecord]) -> None:
    indexes = [
        rr.TimeColumn(TIMELINE, duration=np.array([r.t_s for r in ticks])),
        rr.TimeColumn("tick", sequence=np.array([r.seq for r in ticks])),
    ]
    pose = np.array([r.pose for r in ticks], dtype=np.float64)
    error = np.array([r.error for r in ticks], dtype=np.float64)
    u = np.array([r.u for r in ticks], dtype=np.float64)
    gains = np.array([r.gains for r in ticks], dtype=np.float64)
    timing = np.array([(r.pose_age_s, r.lateness_s, r.compute_s) for r in ticks])
    stream.send_columns(
        "xy/actual", indexes=indexes, columns=rr.Points2D.columns(positions=pose[:, :2])
    )
    heading = 0.08 * np.column_stack((np.cos(pose[:, 2]), np.sin(pose[:, 2])))
    stream.send_columns(
        "xy/robot", indexes=indexes,
        columns=rr.Arrows2D.columns(origins=pose[:, :2], vectors=heading),
    )  # fmt: skip
    columns = {
        "error/ex": error[:, 0], "error/ey": error[:, 1], "error/etheta": error[:, 2],
        "u/v": u[:, 0], "u/omega": u[:, 1],
        "timing/pose_age_s": timing[:, 0], "timing/lateness_s": timing[:, 1],
        "timing/compute_s": timing[:, 2],
        **{f"gains/{name}": gains[:, i] for i, name in enumerate(GAIN_NAMES)},
    }  # fmt: skip
    for entity, values in columns.items():
        stream.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(scalars=values))


def _log_event(stream: rr.RecordingStream, ev: Event) -> None:
    stream.set_time(TIMELINE, duration=ev.t_s)
    level = rr.TextLogLevel.WARN if ev.kind in _FAULT_KINDS else rr.TextLogLevel.INFO
    stream.log("events", rr.TextLog(f"[{ev.kind}] {ev.detail}", level=level))
