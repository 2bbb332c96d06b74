"""NatNetClient against the in-process simulated Motive server, over real loopback UDP."""

from __future__ import annotations

import math
import random
import socket
import time
from collections.abc import Iterator

import pytest

from drivers.hal import Pose2D
from drivers.natnet.client import NatNetClient
from drivers.natnet.frame import FrameOfData
from drivers.natnet.messages import ConnectRequest, decode_packet, encode_connect
from drivers.natnet.protocol import MessageId, NatNetVersion
from drivers.natnet.samples import LatencySource
from drivers.natnet.sim import CircleTruth, FaultOptions, MotiveServer
from drivers.natnet.sim.truth import TruthSource
from drivers.plant import DiffDrivePlant
from tests.natnet.conftest import free_udp_port, wait_until


def group_for_test() -> str:
    return f"239.255.{random.randint(1, 254)}.{random.randint(1, 254)}"


def describes_body(client: NatNetClient, body_id: int) -> bool:
    """Whether the client's newest model definitions describe this rigid body."""
    models = client.model_definitions()
    return models is not None and models.rigid_body(body_id) is not None


class Stack:
    """The simulated Motive servers of one test (``server``), or servers each with a client
    (a call); the fixture closes them all at the test's end."""

    def __init__(self) -> None:
        self.started: list[MotiveServer | NatNetClient] = []

    def server(
        self,
        *,
        multicast: bool = False,
        truth: TruthSource | None = None,
        version: tuple[int, int] = (4, 1),
        faults: FaultOptions | None = None,
        seed: int = 0,
        rate_hz: float = 120.0,
        client_timeout_s: float = 5.0,
        rigid_body_id: int = 1,
    ) -> MotiveServer:
        """A started server on a free data port (and a multicast group, if multicast)."""
        return self._start(multicast, truth, version, faults, seed, rate_hz, client_timeout_s,
                           rigid_body_id)[0]  # fmt: skip

    def _start(
        self,
        multicast: bool,
        truth: TruthSource | None,
        version: tuple[int, int],
        faults: FaultOptions | None,
        seed: int,
        rate_hz: float,
        client_timeout_s: float,
        rigid_body_id: int,
    ) -> tuple[MotiveServer, int, str | None]:
        data_port = free_udp_port()
        group = group_for_test() if multicast else None
        server = MotiveServer(
            CircleTruth(0.5, 9.0) if truth is None else truth,
            command_port=0,
            data_port=data_port,
            multicast_group=group,
            version=version,
            faults=faults,
            seed=seed,
            rate_hz=rate_hz,
            client_timeout_s=client_timeout_s,
            rigid_body_id=rigid_body_id,
        )
        server.start()
        self.started.append(server)
        return server, data_port, group

    def __call__(
        self,
        *,
        multicast: bool = False,
        truth: TruthSource | None = None,
        version: tuple[int, int] = (4, 1),
        faults: FaultOptions | None = None,
        seed: int = 0,
        rate_hz: float = 120.0,
        rigid_body_id: int = 1,
    ) -> tuple[MotiveServer, NatNetClient]:
        """A started server (as :meth:`server`) and a started client of it."""
        server, data_port, group = self._start(multicast, truth, version, faults, seed, rate_hz,
                                               5.0, rigid_body_id)  # fmt: skip
        client = NatNetClient(
            "127.0.0.1",
            command_port=server.command_address[1],
            data_port=data_port,
            multicast_group=group,
        )
        client.start()
        self.started.append(client)
        return server, client


@pytest.fixture
def stack() -> Iterator[Stack]:
    made = Stack()
    yield made
    for item in reversed(made.started):
        item.close() if isinstance(item, NatNetClient) else item.stop()


@pytest.mark.parametrize("version", [(3, 0), (4, 0), (4, 1), (4, 2), (2, 9)], ids=str)
@pytest.mark.parametrize("multicast", [False, True], ids=["unicast", "multicast"])
def test_client_receives_frames(stack: Stack, version: tuple[int, int], multicast: bool) -> None:
    server, client = stack(multicast=multicast, version=version)
    assert wait_until(lambda: client.stats().frames >= 20)
    stats = client.stats()
    assert stats.server_version == NatNetVersion(*version)
    assert stats.garbled == 0 and stats.duplicates == 0
    assert wait_until(lambda: client.model_definitions() is not None)
    assert describes_body(client, 1)
    sample = client.latest_body(1)
    assert sample is not None and sample.tracking_valid
    assert sample.latency_source is (
        LatencySource.SERVER if version >= (3, 0) else LatencySource.FIXED
    )
    if version >= (3, 0):
        assert sample.latency_s == pytest.approx(0.005 + 0.0005, abs=1e-4)
    truth = (
        CircleTruth(0.5, 9.0).pose_at(sample.server_timestamp_s or 0.0)
        if version >= (2, 6)
        else None
    )
    if truth is not None:
        x, _, z = sample.position
        assert (x, -z) == pytest.approx((truth.x_m, truth.y_m), abs=1e-6)
    assert client.diagnose(1) == []


@pytest.mark.timing  # must observe a 0.5 s dropout within 2 s: a starved test thread misses it
def test_plant_truth_and_dropout_and_removal(stack: Stack) -> None:
    plant = DiffDrivePlant(pose=Pose2D(0.3, -0.2, 1.0))
    server, client = stack(truth=plant)
    assert wait_until(lambda: client.latest_body(1) is not None)
    body = client.latest_body(1)
    assert body is not None
    x, _, z = body.position
    assert (x, -z) == pytest.approx((0.3, -0.2), abs=1e-6)
    server.dropout(0.5)
    assert wait_until(
        lambda: (s := client.latest_body(1)) is not None and not s.tracking_valid, 2.0
    )
    assert wait_until(lambda: (s := client.latest_body(1)) is not None and s.tracking_valid, 3.0)
    before = client.stats().model_definitions_received
    server.remove_body()
    assert wait_until(lambda: client.latest_body(1) is None, 2.0)
    assert wait_until(lambda: client.stats().model_definitions_received > before, 3.0)
    models = client.model_definitions()
    assert models is not None and models.rigid_body(1) is None
    server.restore_body()
    assert wait_until(lambda: client.latest_body(1) is not None, 2.0)
    assert wait_until(lambda: describes_body(client, 1), 3.0)


def test_drops_duplicates_and_reorders_are_counted(stack: Stack) -> None:
    faults = FaultOptions(drop_probability=0.1, duplicate_probability=0.1, reorder_probability=0.1)
    server, client = stack(faults=faults, seed=4, rate_hz=200.0)
    assert wait_until(lambda: client.stats().frames >= 300, 10.0)
    stats = client.stats()
    assert stats.gaps > 0 and stats.duplicates > 0 and stats.out_of_order > 0
    assert stats.garbled == 0


def test_garbled_packets_are_counted_and_dropped(stack: Stack) -> None:
    server, client = stack()
    assert wait_until(lambda: client.stats().frames > 5)
    rng = random.Random(1)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
        for _ in range(200):
            junk = bytes(rng.randrange(256) for _ in range(rng.randint(0, 80)))
            attacker.sendto(bytes([7, 0]) + junk, client.command_address)
    assert wait_until(lambda: client.stats().garbled >= 150)
    frames = client.stats().frames
    assert wait_until(lambda: client.stats().frames > frames + 10)
    assert any("did not decode" in line for line in client.diagnose())


def test_server_drops_unicast_client_without_keepalive(stack: Stack) -> None:
    server = stack.server(client_timeout_s=0.4)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        raw.bind(("127.0.0.1", 0))
        raw.settimeout(1.0)
        raw.sendto(encode_connect(ConnectRequest()), server.command_address)
        assert raw.recv(2000)[0] == MessageId.SERVER_INFO
        assert isinstance(decode_packet(raw.recv(2000), server.version), FrameOfData)
        assert wait_until(lambda: not server.clients(), 3.0)
        raw.settimeout(0.3)
        deadline = time.monotonic() + 1.0
        with pytest.raises(socket.timeout):
            while time.monotonic() < deadline:  # drain what was in flight, then silence
                raw.recv(2000)


def test_diagnosis_without_server() -> None:
    port = free_udp_port()
    client = NatNetClient(
        "127.0.0.1", command_port=port, data_port=free_udp_port(), connect_retry_s=0.2
    )
    client.start()
    try:
        assert wait_until(lambda: bool(client.diagnose()), 5.0)
        text = " ".join(client.diagnose())
        assert "no NAT_SERVERINFO" in text and "Local Interface" in text
        assert client.latest_body(1) is None
    finally:
        client.close()


def test_diagnosis_unicast_client_to_multicast_server(stack: Stack) -> None:
    server = stack.server(multicast=True)
    client = NatNetClient(
        "127.0.0.1", command_port=server.command_address[1], data_port=free_udp_port()
    )
    client.start()
    try:
        assert wait_until(
            lambda: any("this client is unicast" in s for s in client.diagnose()), 5.0
        )
        assert any("keep-alive" in line for line in client.diagnose())
    finally:
        client.close()


def test_diagnosis_names_missing_rigid_body(stack: Stack) -> None:
    server, client = stack(rigid_body_id=5)
    assert wait_until(lambda: client.stats().frames > 5)
    assert any("rigid body 9 is not in the frames" in s for s in client.diagnose(9))


def test_bad_client_arguments() -> None:
    with pytest.raises(ValueError):
        NatNetClient("127.0.0.1", keepalive_period_s=2.0)
    with pytest.raises(ValueError):
        MotiveServer(CircleTruth(), version=(1, 0))
    assert math.isfinite(CircleTruth().pose_at(1.0).theta_rad)
