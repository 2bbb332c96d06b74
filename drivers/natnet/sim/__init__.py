"""A simulated OptiTrack Motive server speaking NatNet over real UDP (CLI: ``-m ...sim``)."""

from __future__ import annotations

from drivers.natnet.sim.faults import FaultOptions
from drivers.natnet.sim.server import MotiveServer, TruthLog
from drivers.natnet.sim.truth import CircleTruth, TimedTruth, TruthSource, motive_pose

__all__ = [
    "CircleTruth",
    "FaultOptions",
    "MotiveServer",
    "TimedTruth",
    "TruthLog",
    "TruthSource",
    "motive_pose",
]
