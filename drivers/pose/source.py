"""MocapPoseSource: a drivers.hal.PoseSource over a mocap client's newest rigid-body samples."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Protocol

from drivers.hal import PoseSample, PoseSourceBase
from drivers.pose.pipeline import BodyObservation, PipelineStats, PosePipeline

__all__ = ["BodySource", "MocapPoseSource"]


class BodySource(Protocol):
    """What the pose source needs from a mocap client (NatNetClient satisfies it)."""

    def latest_body(self, rigid_body_id: int) -> BodyObservation | None: ...

    def close(self) -> None: ...


class MocapPoseSource(PoseSourceBase):
    """The robot's pose from one mocap rigid body, through a PosePipeline.

    ``latest()`` runs each new frame through the pipeline once and returns the pose
    (heading unwrapped, ``stamp_s = received_s - latency estimate``) or None when the body
    is missing, invalid, gated or stale. Call ``set_reference_angle`` before each run so the
    unwrapped heading starts on the nominal branch. owns_client: close() closes the client.
    """

    def __init__(
        self,
        client: BodySource,
        rigid_body_id: int,
        pipeline: PosePipeline | None = None,
        *,
        owns_client: bool = True,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._client = client
        self.rigid_body_id = rigid_body_id
        self.pipeline = pipeline or PosePipeline()
        self._owns_client = owns_client
        self._clock = clock
        self._lock = threading.Lock()
        self._seen: tuple[int, float] | None = None
        self._sample: PoseSample | None = None

    @property
    def frame_rotation_rad(self) -> float:  # type: ignore[override]
        """The projection's turn of the ground frame (``[natnet] frame_rotation_rad``)."""
        return self.pipeline.projection.frame_rotation_rad

    def set_reference_angle(self, theta_rad: float) -> None:
        """The next heading is unwrapped onto the branch nearest ``theta_rad``."""
        with self._lock:
            self.pipeline.reset(theta_rad)
            self._seen = None
            self._sample = None

    def latest(self) -> PoseSample | None:
        """The newest valid, plausible and fresh pose, or None."""
        obs = self._client.latest_body(self.rigid_body_id)
        now = self._clock()
        with self._lock:
            if obs is None:
                self._sample = None
                return None
            key = (obs.frame_number, obs.received_s)
            if key != self._seen:
                self._seen = key
                self._sample = self.pipeline.process(obs, now)
            return self.pipeline.fresh(self._sample, now)

    def untracked_reason(self) -> str:
        """Why there is no valid pose now, naming the rigid body (for refusals and start-up;
        not for every tick: it asks the client for its diagnosis)."""
        body = self.rigid_body_id
        obs = self._client.latest_body(body)
        if obs is None:
            explain = getattr(self._client, "diagnose", None)
            lines: list[str] = list(explain(body)) if callable(explain) else []
            why = " ".join(lines) if lines else f"rigid body {body} is not in the mocap frames"
            return f"rigid body {body} is not tracked: {why}"
        if not obs.tracking_valid:
            return f"rigid body {body} is not tracked: Motive streams it as not tracked (occluded)"
        return f"rigid body {body} is not tracked: its pose is stale or implausible (gated)"

    def counters(self) -> dict[str, object]:
        """The mocap client's counters for the daemon's status (empty if it has none)."""
        stats = getattr(self._client, "stats", None)
        if not callable(stats):
            return {}
        s = stats()
        return {
            "rigid_body_id": self.rigid_body_id, "frames": s.frames,
            "rigid_body_ids": list(s.rigid_body_ids), "foreign": s.foreign,
            "last_foreign_source": None if s.last_foreign_source is None
            else f"{s.last_foreign_source[0]}:{s.last_foreign_source[1]}",
            "out_of_order": s.out_of_order, "resyncs": s.resyncs, "garbled": s.garbled,
        }  # fmt: skip

    def age_s(self) -> float | None:
        """Age of the newest accepted pose now, None if there is none."""
        sample = self._sample
        return None if sample is None else self._clock() - sample.stamp_s

    def stats(self) -> PipelineStats:
        """The pipeline's counters."""
        return self.pipeline.stats()

    def close(self) -> None:
        """Close the client if this source owns it."""
        if self._owns_client:
            self._client.close()
