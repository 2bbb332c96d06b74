"""A turned run frame (a fleet robot's) and the world's: outputs and separation in the world."""

from __future__ import annotations

import math
from collections.abc import Mapping

import pytest

from drivers.pose.projection import GroundProjection, UpAxis
from qbotd.config import SafetySection
from qbotd.control.frames import to_world, xy_to_world
from qbotd.control.separation import Neighbour, SeparationGuard

TURN = -2.0 * math.pi / 3.0  # the second of three robots on one circle


def run_frame(x_m: float, y_m: float, theta_rad: float) -> tuple[float, float, float]:
    """A world pose as the turned projection gives it to the daemon (Z-up, no offset)."""
    projection = GroundProjection(up_axis=UpAxis.Z, frame_rotation_rad=TURN)
    half = theta_rad / 2.0
    pose = projection.project((x_m, y_m, 0.0), (0.0, 0.0, math.sin(half), math.cos(half)))
    assert pose is not None
    return pose.x_m, pose.y_m, pose.theta_rad


def test_to_world_undoes_the_projections_turn() -> None:
    world = (0.3, -0.4, 0.5)
    pose = run_frame(*world)
    assert math.hypot(pose[0], pose[1]) == pytest.approx(0.5) and pose[:2] != pytest.approx(world[:2])
    back, nominal, error, raw = to_world(TURN, pose, pose, (0.01, 0.02, 0.003), pose)
    assert back == pytest.approx(world) and nominal == pytest.approx(world)
    assert raw == pytest.approx(world)
    assert math.hypot(error[0], error[1]) == pytest.approx(math.hypot(0.01, 0.02))
    assert error[2] == 0.003  # a heading difference does not turn
    assert xy_to_world(pose[0], pose[1], TURN) == pytest.approx(world[:2])


class Table:
    def __init__(self, neighbours: Mapping[str, Neighbour]) -> None:
        self.neighbours = neighbours

    def snapshot(self) -> Mapping[str, Neighbour]:
        return self.neighbours


@pytest.mark.parametrize("turn", [0.0, TURN])
def test_separation_compares_in_the_world_frame(turn: float) -> None:
    events: list[str] = []
    guard = SeparationGuard(SafetySection(), lambda kind, _d, _s: events.append(kind), turn)
    guard.source = Table({"qbot3": Neighbour("qbot3", 0.3, -0.2, 0.0)})  # world frame
    pose = run_frame(0.3, -0.4, 0.0) if turn else (0.3, -0.4, 0.0)
    guard.update(pose, 0.1)
    reason = guard.violation(0.1)
    assert reason is not None and "qbot3" in reason and events[-1] == "separation"
    far = run_frame(-0.5, 0.5, 0.0) if turn else (-0.5, 0.5, 0.0)
    guard.update(far, 0.2)
    assert guard.violation(0.2) is None
