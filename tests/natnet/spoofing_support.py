"""Helpers of the spoofing tests: a spoofed frame, and what the client accepted."""

from __future__ import annotations

import threading
from typing import Protocol

from drivers.hal import Pose2D
from drivers.natnet.client import NatNetClient
from drivers.natnet.frame import FrameOfData, RigidBody
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import encode_packet
from drivers.natnet.protocol import MessageId, NatNetVersion
from drivers.natnet.sim import MotiveServer

V41 = NatNetVersion(4, 1)
TRUE_POSE = Pose2D(0.3, -0.2, 1.0)
OFFSET_M = 0.15  # the attack of issue 9: the true pose shifted by 0.15 m
SPOOFER_HOST = "127.0.0.2"
SPOOFED_FRAMES = 200


def spoofed_frame(number: int, body_id: int = 1) -> bytes:
    """A well-formed 4.1 frame putting the body 0.15 m off its true place (Y-up: x, -z)."""
    x, z = TRUE_POSE.x_m + OFFSET_M, -TRUE_POSE.y_m
    body = RigidBody(body_id, (x, 0.12, z), (0.0, 0.0, 0.0, 1.0), 0.0001, 1)
    frame = FrameOfData(number, rigid_bodies=(body,), timestamp_s=number / 120.0, params=0,
                        mid_exposure_ticks=1, data_received_ticks=2, transmit_ticks=3,
                        precision_s=0, precision_fraction=0, version=V41)  # fmt: skip
    return encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, V41))


class Recorder:
    """Every frame the client accepted (its on_frame callback, on the receive thread)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.frames: list[FrameOfData] = []

    def __call__(self, frame: FrameOfData, received_s: float) -> None:
        with self.lock:
            self.frames.append(frame)

    def positions_x(self) -> list[float]:
        with self.lock:
            return [b.position[0] for f in self.frames for b in f.rigid_bodies]

    def numbers(self) -> list[int]:
        with self.lock:
            return [f.frame_number for f in self.frames]


# A started server, its client, what the client accepted, and (multicast group, data port).
Setup = tuple[MotiveServer, NatNetClient, Recorder, tuple[str | None, int]]


class MakeSetup(Protocol):
    def __call__(self, *, multicast: bool = False, resync_frames: int = 3) -> Setup: ...
