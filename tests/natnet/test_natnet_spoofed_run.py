"""The attack of issue 9, end to end: during a run on the simulated world, an ordinary socket
on another address sends well-formed frames of the true pose shifted 0.15 m, numbered ahead
of Motive's. Before the fix the daemon controlled on them and drove the robot 0.147 m off
its path; now its measured pose stays on the true one.
"""

from __future__ import annotations

import math
import socket
import threading
from collections.abc import Callable

import pytest

from drivers.natnet.client import NatNetClient
from drivers.natnet.frame import FrameOfData, RigidBody
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import encode_packet
from drivers.natnet.protocol import MessageId, NatNetVersion
from drivers.pose.source import MocapPoseSource
from tests.hil.conftest import Hil, hil  # noqa: F401 - the fixture

V41 = NatNetVersion(4, 1)
OFFSET_M = 0.15
SPOOF_PERIOD_S = 1.0 / 240.0  # twice Motive's rate
# Measured pose (the newest tick's) against the truth when the spoofer sends. Measured, 3
# runs, load 5 to 7: median 4.8 mm (pose latency x speed), max 15 to 40 mm (a tick that
# came late under load); before the fix, 0.15 m once the spoofed frames took over.
P90_GAP_M = 0.05
MEDIAN_GAP_M = 0.02


def shifted_frame(number: int, x_m: float, y_m: float, theta_rad: float) -> bytes:
    """A 4.1 frame of rigid body 1 at (x + 0.15, y, theta), Y-up as Motive streams it."""
    half = 0.5 * theta_rad
    body = RigidBody(1, (x_m + OFFSET_M, 0.12, -y_m), (0.0, math.sin(half), 0.0, math.cos(half)),
                     0.0001, 1)  # fmt: skip
    frame = FrameOfData(number, rigid_bodies=(body,), timestamp_s=number / 120.0, params=0,
                        mid_exposure_ticks=1, data_received_ticks=2, transmit_ticks=3,
                        precision_s=0, precision_fraction=0, version=V41)  # fmt: skip
    return encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, V41))


@pytest.mark.system
def test_spoofed_frames_during_a_run_do_not_steer_the_robot(hil: Callable[..., Hil]) -> None:  # noqa: F811
    rig = hil(run__max_duration_s=6.0)
    assert rig.wait_for(lambda: bool(rig.world.motive.clients()), 20.0)
    target = rig.world.motive.clients()[0]  # the daemon's NatNet command socket
    assert rig.wait_for(lambda: rig.mode() in ("starting", "running"), 20.0)
    stop = threading.Event()
    gaps: list[float] = []
    sent = [0]

    def attack() -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
            attacker.bind(("127.0.0.2", 0))
            while not stop.wait(SPOOF_PERIOD_S):
                truth = rig.world.truth()
                number = rig.world.motive.frames_produced + 500
                attacker.sendto(shifted_frame(number, truth.x_m, truth.y_m, truth.theta_rad),
                                target)  # fmt: skip
                sent[0] += 1
                ticks = rig.capture.ticks
                if ticks and ticks[-1].mode == "running":
                    x, y, _ = ticks[-1].pose
                    gaps.append(math.hypot(x - truth.x_m, y - truth.y_m))

    thread = threading.Thread(target=attack, daemon=True)
    thread.start()
    try:
        result = rig.finish(timeout_s=40.0)
    finally:
        stop.set()
        thread.join(5.0)
    # 1240 to 1264 sent on an idle machine, 195 beside two busy processes (one GIL shared
    # with the daemon and the world): 100 is enough for a median and a p90
    assert sent[0] > 100 and len(gaps) > 100
    gaps.sort()
    median, p90 = gaps[len(gaps) // 2], gaps[int(0.9 * len(gaps))]
    assert median < MEDIAN_GAP_M and p90 < P90_GAP_M, (
        f"measured pose off the truth by {median:.3f} m (median), {p90:.3f} m (p90)"
    )
    assert result.mode == "finished", (result.mode, result.reason)
    drivers = rig.service.drivers
    assert drivers is not None and isinstance(drivers.pose, MocapPoseSource)
    client = drivers.pose._client
    assert isinstance(client, NatNetClient)
    # UDP on loopback may drop datagrams when the receive buffer is full (1316 of 1327
    # counted once under load); every one that arrived is counted, none is used
    assert client.stats().foreign >= 0.9 * sent[0]
