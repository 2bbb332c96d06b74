"""Projection, gating, the pipeline and the mocap pose source (the latter over real UDP)."""

from __future__ import annotations

import math
import time

import pytest

from drivers.hal import Pose2D, PoseSource
from drivers.natnet.client import NatNetClient
from drivers.natnet.sim import CircleTruth, MotiveServer
from drivers.pose import (
    GateLimits,
    GroundProjection,
    MocapPoseSource,
    PoseGate,
    PosePipeline,
    UpAxis,
    wrap_angle,
)
from tests.pose.conftest import observation


@pytest.mark.parametrize("psi", [0.0, 0.5, -2.0, math.pi - 1e-6, 3.0])
def test_y_up_projection_inverts_the_simulators_conversion(psi: float) -> None:
    obs = observation(0.3, -1.2, psi)
    pose = GroundProjection().project(obs.position, obs.orientation)
    assert pose is not None
    assert (pose.x_m, pose.y_m) == pytest.approx((0.3, -1.2))
    assert wrap_angle(pose.theta_rad - psi) == pytest.approx(0.0, abs=1e-12)
    qx, qy, qz, qw = obs.orientation
    negated = GroundProjection().project(obs.position, (-qx, -qy, -qz, -qw))
    assert negated is not None
    assert negated.theta_rad == pytest.approx(pose.theta_rad)


def test_z_up_and_yaw_offset() -> None:
    half = 0.4
    pose = GroundProjection(UpAxis.Z, yaw_offset_rad=0.1).project(
        (1.0, 2.0, 0.3), (0.0, 0.0, math.sin(half), math.cos(half))
    )
    assert pose is not None
    assert (pose.x_m, pose.y_m) == (1.0, 2.0) and pose.theta_rad == pytest.approx(0.9)


@pytest.mark.parametrize(
    "q", [(0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 3.0)]
)
def test_degenerate_quaternions_give_no_pose(q: tuple[float, float, float, float]) -> None:
    assert GroundProjection().project((0.0, 0.0, 0.0), q) is None


def test_invalid_bodies_never_yield_a_pose() -> None:
    pipeline = PosePipeline()
    assert pipeline.process(observation(0.0, 0.0, 0.0, valid=False), 0.0) is None
    assert pipeline.process(observation(0.5, 0.0, 1.0, t_s=0.01), 0.01) is not None
    assert pipeline.process(observation(0.0, 0.0, 0.0, t_s=0.02, valid=False), 0.02) is None
    assert pipeline.stats().invalid == 2


def test_gate_rejects_a_marker_swap_and_reacquires_a_real_move() -> None:
    gate = PoseGate(GateLimits(reacquire_samples=5))
    assert gate.accept(Pose2D(0.0, 0.0, 0.0), 0.0)
    assert not gate.accept(Pose2D(2.0, 0.0, 0.0), 0.01)  # 200 m/s: a swap
    assert gate.accept(Pose2D(0.01, 0.0, 0.01), 0.02)
    assert not gate.accept(Pose2D(0.01, 0.0, math.pi), 0.03)  # heading flip
    results = [gate.accept(Pose2D(3.0, 1.0, 0.0), 0.04 + 0.01 * i) for i in range(5)]
    assert results == [False] * 4 + [True] and gate.reacquired == 1


def test_pipeline_unwraps_and_marks_stale() -> None:
    pipeline = PosePipeline(max_age_s=0.1)
    pipeline.reset(2 * math.pi)
    sample = pipeline.process(observation(0.5, 0.0, 0.1, t_s=1.0), 1.0)
    assert sample is not None and sample.pose_in_world.theta_rad == pytest.approx(2 * math.pi + 0.1)
    assert pipeline.process(observation(0.5, 0.0, 0.2, t_s=1.01), 2.0) is None
    assert pipeline.stats().stale == 1


@pytest.mark.timing  # >= 100 fresh frames polled in 6 s, and a 0.5 s dropout seen
def test_mocap_pose_source_over_udp() -> None:
    server = MotiveServer(CircleTruth(0.5, 2.0), command_port=0, data_port=0, rigid_body_id=4)
    server.start()
    client = NatNetClient("127.0.0.1", command_port=server.command_address[1], data_port=0)
    client.start()
    source: PoseSource = MocapPoseSource(client, 4)
    assert isinstance(source, MocapPoseSource)
    source.set_reference_angle(10 * math.pi)
    try:
        deadline = time.monotonic() + 6.0
        thetas: list[tuple[int, float, float, float]] = []
        while time.monotonic() < deadline and len(thetas) < 300:
            sample = source.latest()
            if sample is not None and (not thetas or sample.frame != thetas[-1][0]):
                thetas.append(
                    (
                        sample.frame,
                        sample.pose_in_world.theta_rad,
                        sample.stamp_s,
                        sample.received_s,
                    )
                )
            time.sleep(0.005)
        assert len(thetas) >= 100
        # A full lap takes 2 s: the heading must grow continuously from the 10 pi branch.
        assert 9 * math.pi < thetas[0][1] < 11.5 * math.pi
        for (f0, a, _, _), (f1, b, _, _) in zip(thetas, thetas[1:], strict=False):
            assert 0.0 <= b - a <= (f1 - f0) * (2 * math.pi / 2.0 / 120.0) + 1e-4
        assert thetas[-1][1] - thetas[0][1] > math.pi
        assert all(r - s == pytest.approx(0.0055, abs=1e-4) for _, _, s, r in thetas)
        server.dropout(0.5)
        assert _wait_none(source)
    finally:
        source.close()
        server.stop()


def _wait_none(source: PoseSource, timeout_s: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if source.latest() is None:
            return True
        time.sleep(0.005)
    return False
