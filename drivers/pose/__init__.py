"""The reusable pose pipeline: ground projection, validity, gating, unwrapping, pose age."""

from __future__ import annotations

from drivers.pose.gating import GateLimits, PoseGate
from drivers.pose.pipeline import BodyObservation, PipelineStats, PosePipeline
from drivers.pose.projection import GroundProjection, UpAxis, wrap_angle
from drivers.pose.source import BodySource, MocapPoseSource
from drivers.pose.unwrap import AngleUnwrapper

__all__ = [
    "AngleUnwrapper",
    "BodyObservation",
    "BodySource",
    "GateLimits",
    "GroundProjection",
    "MocapPoseSource",
    "PipelineStats",
    "PoseGate",
    "PosePipeline",
    "UpAxis",
    "wrap_angle",
]
