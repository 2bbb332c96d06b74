"""Frames are timed by their arrival, not by when the receive thread got to read them: the
kernel's stamp (``drivers.natnet.arrival``), carried to the monotonic clock."""

from __future__ import annotations

import socket
import struct
import time

import pytest

from drivers.natnet.arrival import MAX_ARRIVAL_AGE_S, SCM_TIMESTAMPNS, arrival_s
from drivers.natnet.client import NatNetClient
from tests.natnet.conftest import free_udp_port, send_holding_the_gil, wait_until
from tests.natnet.spoofing_support import V41, spoofed_frame

KEEP_S = 0.2  # the receive thread kept from reading this long after the frame came


def stamp(real_s: float, layout: str = "=qq") -> list[tuple[int, int, bytes]]:
    seconds = int(real_s)
    return [(socket.SOL_SOCKET, SCM_TIMESTAMPNS,
             struct.pack(layout, seconds, round((real_s - seconds) * 1e9)))]  # fmt: skip


@pytest.mark.parametrize("layout", ["=qq", "=ii"], ids=["64-bit timespec", "32-bit timespec"])
def test_the_stamp_moves_the_read_back_by_the_wait(layout: str) -> None:
    assert arrival_s(stamp(1000.0, layout), 50.0, 1000.05) == pytest.approx(49.95, abs=1e-6)


@pytest.mark.parametrize(
    "ancillary",
    [
        [],
        stamp(1000.1),  # after the read: the real-time clock was set back in between
        stamp(1000.0 - MAX_ARRIVAL_AGE_S - 0.1),  # too old to be a wait: set forward
        [(socket.SOL_SOCKET, SCM_TIMESTAMPNS + 1, bytes(16))],  # another message
        [(socket.SOL_SOCKET, SCM_TIMESTAMPNS, bytes(4))],  # truncated
    ],
    ids=["none", "after the read", "too old", "another kind", "truncated"],
)
def test_without_a_stamp_that_can_be_right_the_read_is_the_time(
    ancillary: list[tuple[int, int, bytes]],
) -> None:
    assert arrival_s(ancillary, 50.0, 1000.0) == 50.0


def test_a_frame_read_late_keeps_its_arrival_time() -> None:
    """The GIL held in C from the frame's send on: the receive thread wakes to it but
    cannot read it for KEEP_S. Timed by its read, the sample would be KEEP_S younger than
    it is (the code before: received_s KEEP_S after the send)."""
    client = NatNetClient("127.0.0.1", command_port=free_udp_port(), version=V41)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sender.bind(("127.0.0.1", 0))
        client.start()
        to = client.command_address
        sender.sendto(spoofed_frame(1), to)  # the server's address: the stream's frames
        assert wait_until(lambda: client.latest_body(1) is not None)
        sent_s = time.monotonic()
        send_holding_the_gil(sender, spoofed_frame(2), to, 1, then_keep_s=KEEP_S)
        held_until_s = time.monotonic()

        def second() -> bool:
            sample = client.latest_body(1)
            return sample is not None and sample.frame_number == 2

        assert wait_until(second)
        sample = client.latest_body(1)
    finally:
        client.close()
        sender.close()
    assert sample is not None and held_until_s - sent_s >= KEEP_S
    assert sent_s - 0.001 <= sample.received_s < sent_s + 0.05, sample.received_s - sent_s
