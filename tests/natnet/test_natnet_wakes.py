"""Thread wake-ups, counted over real loopback UDP: the simulated Motive wakes once per frame
(it used to wake twice: to make a frame, then to send it), the client once per datagram."""

from __future__ import annotations

import contextlib
import socket
import time
from collections.abc import Iterator

from drivers.natnet.client import POLL_S, NatNetClient
from drivers.natnet.messages import encode_packet
from drivers.natnet.protocol import MessageId
from drivers.natnet.sim import CircleTruth, MotiveServer
from drivers.natnet.sim.server import MAX_WAIT_S
from tests.natnet.conftest import free_udp_port, send_holding_the_gil, wait_until

WINDOW_S = 1.0
BURST = 1000  # queued whole: well under the client's 1 MiB receive buffer


@contextlib.contextmanager
def streaming(frames: int) -> Iterator[tuple[MotiveServer, NatNetClient]]:
    """A simulated Motive at 120 Hz and a client that has accepted ``frames`` frames."""
    data_port = free_udp_port()
    with MotiveServer(CircleTruth(0.5, 9.0), command_port=0, data_port=data_port,
                      rate_hz=120.0) as server:  # fmt: skip
        client = NatNetClient("127.0.0.1", command_port=server.command_address[1],
                              data_port=data_port)  # fmt: skip
        with client:
            assert wait_until(lambda: client.stats().frames >= frames, timeout_s=10.0)
            yield server, client


def test_server_and_client_wake_once_per_frame() -> None:
    """Bounds, not rates: on a stalled machine each thread wakes less (several frames per
    wake), never more; so these hold however loaded the machine is."""
    with streaming(20) as (server, client):
        s0, c0, t0 = server.wakes, client.stats(), time.monotonic()
        f0, k0 = server.frames_produced, c0.keepalives_sent
        time.sleep(WINDOW_S)
        s1, c1, t1 = server.wakes, client.stats(), time.monotonic()
        f1, k1 = server.frames_produced, c1.keepalives_sent
    elapsed_s = t1 - t0
    frames, requests = f1 - f0, k1 - k0 + 2  # keep-alives (and a model request) wake it too
    assert frames >= 30  # the stream really ran
    # the server: one wake per frame, one per request, and a timeout at most every MAX_WAIT_S
    assert s1 - s0 <= frames + requests + elapsed_s / MAX_WAIT_S + 2, (s1 - s0, frames)
    # the client: one wake per datagram, or one per poll period without one
    assert c1.wakes - c0.wakes <= (c1.packets - c0.packets) + elapsed_s / POLL_S + 2


def test_a_queue_of_datagrams_is_read_in_batches() -> None:
    """Between frames a wake reads one datagram and stops (no failed read after it); a
    wake right after the one before (``BURST_GAP_S``) means more are queued and reads a
    batch. Were every wake to read one, a queue would cost a wake per datagram."""
    with streaming(10) as (_, client):
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sender.bind(("127.0.0.2", 0))
            c0 = client.stats()
            burst = encode_packet(MessageId.KEEP_ALIVE)  # foreign: counted, dropped
            send_holding_the_gil(sender, burst, client.command_address, BURST)
            assert wait_until(lambda: client.stats().foreign - c0.foreign >= BURST // 2,
                              timeout_s=10.0)  # fmt: skip
            time.sleep(0.1)
            c1 = client.stats()
        finally:
            sender.close()
    packets, wakes = c1.packets - c0.packets, c1.wakes - c0.wakes
    assert packets >= BURST // 2
    assert wakes < packets / 4, (wakes, packets)
