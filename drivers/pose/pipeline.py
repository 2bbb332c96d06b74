"""The pose pipeline: validity, projection, gating, unwrapping and staleness of mocap bodies."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from drivers.hal import Pose2D, PoseSample
from drivers.pose.gating import PoseGate
from drivers.pose.projection import GroundProjection
from drivers.pose.unwrap import AngleUnwrapper

__all__ = ["BodyObservation", "PipelineStats", "PosePipeline"]


class BodyObservation(Protocol):
    """A rigid-body observation (what ``NatNetClient.latest_body`` returns)."""

    @property
    def frame_number(self) -> int: ...
    @property
    def received_s(self) -> float: ...
    @property
    def stamp_s(self) -> float: ...
    @property
    def position(self) -> tuple[float, float, float]: ...
    @property
    def orientation(self) -> tuple[float, float, float, float]: ...
    @property
    def tracking_valid(self) -> bool: ...


@dataclass(frozen=True, slots=True)
class PipelineStats:
    """Why observations did not become poses (counts since creation)."""

    accepted: int
    invalid: int
    degenerate: int
    gated: int
    stale: int
    ambiguous_gaps: int


class PosePipeline:
    """Observation -> PoseSample with an unwrapped heading, or None.

    An observation gives no pose when its tracking-valid bit is clear, when its position or
    quaternion is unusable (never a zero pose), when the gate rejects it as a jump, or when
    it is older than max_age_s at ``now_s``.
    """

    def __init__(
        self,
        projection: GroundProjection | None = None,
        *,
        unwrapper: AngleUnwrapper | None = None,
        gate: PoseGate | None = None,
        max_age_s: float = 0.1,
    ) -> None:
        if not max_age_s > 0.0:
            raise ValueError(f"max_age_s must be > 0, got {max_age_s}")
        self.projection = projection or GroundProjection()
        self.unwrapper = unwrapper or AngleUnwrapper()
        self.gate = gate if gate is not None else PoseGate()
        self.max_age_s = max_age_s
        self._counts = {"accepted": 0, "invalid": 0, "degenerate": 0, "gated": 0, "stale": 0}

    def reset(self, reference_rad: float) -> None:
        """Start a new run: the next heading lands on the branch nearest ``reference_rad``."""
        self.unwrapper.reset(reference_rad)
        self.gate.reset()

    def stats(self) -> PipelineStats:
        """A snapshot of the counters."""
        c = self._counts
        return PipelineStats(
            c["accepted"], c["invalid"], c["degenerate"], c["gated"], c["stale"],
            self.unwrapper.ambiguous_gaps,
        )  # fmt: skip

    def process(self, obs: BodyObservation, now_s: float) -> PoseSample | None:
        """The pose of one new observation (call once per frame)."""
        if not obs.tracking_valid:
            self._counts["invalid"] += 1
            return None
        ground = self.projection.project(obs.position, obs.orientation)
        if ground is None or not math.isfinite(obs.stamp_s):
            self._counts["degenerate"] += 1
            return None
        if not self.gate.accept(ground, obs.stamp_s):
            self._counts["gated"] += 1
            return None
        theta_rad = self.unwrapper.update(ground.theta_rad, obs.stamp_s)
        sample = PoseSample(
            Pose2D(ground.x_m, ground.y_m, theta_rad), obs.stamp_s, obs.received_s, obs.frame_number
        )
        if now_s - sample.stamp_s > self.max_age_s:
            self._counts["stale"] += 1
            return None
        self._counts["accepted"] += 1
        return sample

    def fresh(self, sample: PoseSample | None, now_s: float) -> PoseSample | None:
        """``sample`` if it is still younger than max_age_s at ``now_s``."""
        if sample is None or now_s - sample.stamp_s > self.max_age_s:
            return None
        return sample
