"""The simulated Motive's cheap path: its one-pack frames are write_frame's bytes, its truth
is read once per frame and taken back to the exposure time, its outbox and client list."""

from __future__ import annotations

import math
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.hal import Pose2D
from drivers.natnet.frame import FrameOfData, RigidBody
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import encode_packet
from drivers.natnet.protocol import SUPPORTED_VERSIONS, MessageId, NatNetVersion
from drivers.natnet.sim import CircleTruth
from drivers.natnet.sim.clients import Address, UnicastClients
from drivers.natnet.sim.encoder import FrameEncoder
from drivers.natnet.sim.faults import Delivery, FaultOptions, Faults
from drivers.natnet.sim.outbox import Outbox
from drivers.natnet.sim.scene import Scene
from drivers.natnet.sim.truth import TruthReader
from drivers.plant import DiffDrivePlant
from tests.natnet.conftest import f32

_F32 = st.floats(width=32, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(version=st.sampled_from(SUPPORTED_VERSIONS), with_body=st.booleans(),
       number=st.integers(-(2**31), 2**31 - 1), body_id=st.integers(-(2**31), 2**31 - 1),
       pose=st.tuples(*[_F32] * 8), params=st.integers(-(2**15), 2**15 - 1),
       body_params=st.integers(0, 1), ticks=st.tuples(*[st.integers(0, 2**64 - 1)] * 3),
       precision=st.tuples(*[st.integers(0, 2**32 - 1)] * 2),
       stamp=st.floats(0.0, 1e5))  # fmt: skip
def test_one_pack_frames_are_write_frames_bytes(
    version: NatNetVersion, with_body: bool, number: int, body_id: int,
    pose: tuple[float, float, float, float, float, float, float, float], params: int, body_params: int, ticks: tuple[int, int, int],
    precision: tuple[int, int], stamp: float,
) -> None:  # fmt: skip
    if not version.at_least(2, 7):
        stamp = f32(stamp)
    # write_frame writes a mean error of -0.0 as 0.0 (``or 0.0``); the scene's is 0.0002
    body = (body_id, pose[0:3], pose[3:7], pose[7] + 0.0, body_params)
    packet = FrameEncoder(version).encode(
        number, body if with_body else None, timestamp_s=stamp, ticks=ticks,
        precision=precision, params=params,
    )  # fmt: skip
    frame = FrameOfData(
        number, rigid_bodies=(RigidBody(*body),) if with_body else (), timestamp_s=stamp,
        mid_exposure_ticks=ticks[0], data_received_ticks=ticks[1], transmit_ticks=ticks[2],
        precision_s=precision[0], precision_fraction=precision[1], params=params,
    )  # fmt: skip
    assert packet == encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, version))


def scene(seed: int) -> Scene:
    options = FaultOptions(position_noise_m=0.002, angle_noise_rad=0.01, dropout_probability=0.05,
                           dropout_duration_s=0.03)  # fmt: skip
    return Scene(Faults(options, seed), rigid_body_id=3, rigid_body_name="qbot", height_m=0.12,
                 latency_s=0.005, clock_hz=10_000_000)  # fmt: skip


def test_scene_packets_equal_its_frames_written_with_every_fault_of_the_scene() -> None:
    """Two scenes on one seed: packet() and write_frame(frame()) give the same bytes frame by
    frame, through noise, random dropouts, body removal and the models-changed flag."""
    truth = CircleTruth(0.5, 9.0)
    compared = invalid = removed = changed = 0
    for version in SUPPORTED_VERSIONS:
        fast, slow = scene(seed=version.minor), scene(seed=version.minor)
        encoder = FrameEncoder(version)
        for n in range(300):
            if n in (100, 140):
                for s in (fast, slow):
                    s.set_removed(n == 100)
            t_s = n / 120.0
            frame = slow.frame(n, t_s, truth.pose_at(t_s))
            packet = fast.packet(n, t_s, truth.pose_at(t_s), encoder)
            assert packet == encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, version))
            compared += 1
            invalid += bool(frame.rigid_bodies) and not frame.rigid_bodies[0].tracking_valid
            removed += not frame.rigid_bodies
            changed += frame.models_changed
    assert compared == 300 * len(SUPPORTED_VERSIONS)
    assert invalid > 0 and removed == 40 * len(SUPPORTED_VERSIONS)
    assert changed == 6 * len(SUPPORTED_VERSIONS)


def test_a_timed_truth_is_asked_for_the_exposure_time_itself() -> None:
    truth = CircleTruth(0.5, 9.0)
    reader = TruthReader(truth)
    reader.read(1.005)
    assert reader.at(1.0) == truth.pose_at(1.0)


def test_a_live_truth_read_at_send_time_is_taken_back_to_the_exposure_time() -> None:
    """Reads one frame period apart, latency after each exposure: the pose at the exposure
    time is interpolated, exact for a uniform motion, the heading the short way round."""
    now = [0.0]

    def moving() -> Pose2D:  # x at 1 m/s, heading at 2 rad/s, wrapped to (-pi, pi]
        return Pose2D(now[0], 0.0, math.remainder(3.0 + 2.0 * now[0], 2.0 * math.pi))

    reader = TruthReader(moving)
    period_s, latency_s = 1.0 / 120.0, 0.005
    now[0] = latency_s
    reader.read(latency_s)
    assert reader.at(0.0) == moving()  # the first frame has nothing to go back to
    for n in range(1, 240):
        now[0] = n * period_s + latency_s
        reader.read(now[0])
        pose = reader.at(n * period_s)
        assert math.isclose(pose.x_m, n * period_s, abs_tol=1e-12)
        want = 3.0 + 2.0 * n * period_s
        assert abs(math.remainder(pose.theta_rad - want, 2.0 * math.pi)) < 1e-9


def test_a_plant_truth_is_its_current_pose_when_read_once() -> None:
    plant = DiffDrivePlant(pose=Pose2D(0.4, 0.0, 1.5))
    reader = TruthReader(plant)
    reader.read(0.01)
    assert reader.at(0.0) == Pose2D(0.4, 0.0, 1.5)


def test_the_outbox_drops_duplicates_and_reorders() -> None:
    box = Outbox()
    box.put(1.0, b"a", Delivery.SEND)
    box.put(2.0, b"b", Delivery.DROP)
    box.put(3.0, b"c", Delivery.DUPLICATE)
    box.put(4.0, b"d", Delivery.REORDER)
    box.put(5.0, b"e", Delivery.SEND)
    assert box.next_s == 1.0
    assert box.pop_due(0.5) is None
    sent = []
    while (packet := box.pop_due(10.0)) is not None:
        sent.append(packet)
    assert sent == [b"a", b"c", b"c", b"e", b"d"] and box.next_s == math.inf


def targets(clients: UnicastClients) -> tuple[Address, ...]:
    """The clients' targets now. (A call: mypy would carry what one assertion proved about
    the attribute past the expire that changes it.)"""
    return clients.targets


def test_unicast_clients_expire_only_after_their_timeout() -> None:
    clients = UnicastClients(timeout_s=1.0)
    a, b = ("127.0.0.1", 5000), ("127.0.0.1", 5001)
    clients.connect(a, 0.0)
    clients.connect(b, 0.5)
    clients.heard(a, 0.9)
    clients.heard(("127.0.0.1", 9), 0.9)  # a keep-alive from a stranger registers nobody
    clients.expire(1.2)  # a was heard at 0.9: both stay
    assert targets(clients) == (a, b)
    clients.expire(1.6)  # b silent since 0.5
    assert targets(clients) == (a,)
    clients.disconnect(a)
    assert targets(clients) == () and clients.addresses() == ()


def test_random_fault_draws_are_the_same_on_both_paths() -> None:
    """The one-pack path draws from the fault generator exactly as the frame path does."""
    rng = random.Random(3)
    fast, slow = scene(seed=42), scene(seed=42)
    encoder = FrameEncoder(NatNetVersion(4, 1))
    for n in range(500):
        truth = Pose2D(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-4, 4))
        fast.packet(n, n / 120.0, truth, encoder)
        slow.frame(n, n / 120.0, truth)
    assert fast.faults.delivery() == slow.faults.delivery()
    assert fast.faults.noisy(Pose2D(0, 0, 0)) == slow.faults.noisy(Pose2D(0, 0, 0))
