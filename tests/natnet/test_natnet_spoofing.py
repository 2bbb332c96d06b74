"""Spoofed and renumbered mocap over real loopback UDP: only the server's datagrams steer.

The simulated Motive serves on 127.0.0.1; the spoofer is an ordinary socket on 127.0.0.2
(another host, as a lab would see it: Linux routes all of 127/8 to the loopback card), or
on 127.0.0.1 with another port where the port rule is what is tested.
"""

from __future__ import annotations

import logging
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator

import pytest

from drivers.natnet.client import NatNetClient
from drivers.natnet.messages import ServerInfo, encode_packet, encode_server_info
from drivers.natnet.models import ModelDefinitions, RigidBodyDescription
from drivers.natnet.models_codec import write_model_definitions
from drivers.natnet.protocol import MessageId
from drivers.natnet.sequence import FrameSequence, Verdict
from drivers.natnet.sim import MotiveServer
from tests.natnet.conftest import free_udp_port, wait_until
from tests.natnet.spoofing_support import (
    SPOOFED_FRAMES,
    SPOOFER_HOST,
    TRUE_POSE,
    V41,
    MakeSetup,
    Recorder,
    Setup,
    spoofed_frame,
)


@pytest.fixture
def setup() -> Iterator[MakeSetup]:
    started: list[MotiveServer | NatNetClient] = []

    def make(*, multicast: bool = False, resync_frames: int = 3) -> Setup:
        group = f"239.255.77.{1 + free_udp_port() % 250}" if multicast else None
        data_port = free_udp_port()
        server = MotiveServer(lambda: TRUE_POSE, command_port=0, data_port=data_port,
                              multicast_group=group)  # fmt: skip
        server.start()
        started.append(server)
        recorder = Recorder()
        client = NatNetClient("127.0.0.1", command_port=server.command_address[1],
                              data_port=data_port, multicast_group=group, on_frame=recorder,
                              resync_frames=resync_frames)  # fmt: skip
        client.start()
        started.append(client)
        assert wait_until(lambda: client.stats().frames >= 10)
        return server, client, recorder, (group, data_port)

    yield make
    for item in reversed(started):
        item.close() if isinstance(item, NatNetClient) else item.stop()


def frames_past(client: NatNetClient, count: int) -> Callable[[], bool]:
    """Whether the client has accepted more than ``count`` frames (a predicate)."""
    return lambda: client.stats().frames > count


def spoofer(host: str = SPOOFER_HOST) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((host, 0))
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    return sock


def assert_never_spoofed(client: NatNetClient, recorder: Recorder) -> None:
    xs = recorder.positions_x()
    assert xs and all(x == pytest.approx(TRUE_POSE.x_m, abs=1e-6) for x in xs)
    sample = client.latest_body(1)
    assert sample is not None and sample.position[0] == pytest.approx(TRUE_POSE.x_m, abs=1e-6)


@pytest.mark.parametrize("multicast", [False, True], ids=["unicast", "multicast"])
def test_spoofed_frames_from_another_host_never_reach_the_pose(setup: MakeSetup, multicast: bool) -> None:
    server, client, recorder, (group, data_port) = setup(multicast=multicast)
    target = (group, data_port) if multicast else client.command_address
    with spoofer() as attacker:
        for i in range(SPOOFED_FRAMES):
            newest = client.stats().last_frame_number or 0
            attacker.sendto(spoofed_frame(newest + 1 + i % 3), target)
            if i % 20 == 0:  # let real frames interleave with the spoofed ones
                assert wait_until(frames_past(client, client.stats().frames), 2.0)
    frames = client.stats().frames
    assert wait_until(lambda: client.stats().frames > frames + 10)
    assert_never_spoofed(client, recorder)
    assert wait_until(lambda: client.stats().foreign >= SPOOFED_FRAMES, 5.0)
    stats = client.stats()
    assert stats.foreign == SPOOFED_FRAMES and stats.last_foreign_source is not None
    assert stats.last_foreign_source[0] == SPOOFER_HOST and stats.garbled == 0
    assert_never_spoofed(client, recorder)
    assert any(f"{SPOOFED_FRAMES} datagrams not from the server 127.0.0.1" in line
               for line in client.diagnose(1))  # fmt: skip


def test_replies_only_count_from_the_command_port(setup: MakeSetup) -> None:
    """The port rule: on the server's own address, server info and model definitions from any
    port but the command port are dropped (a forged 3.0 server info would garble every 4.1
    frame; forged model definitions would rename the body)."""
    server, client, recorder, _ = setup()
    forged_info = ServerInfo("Motive", (3, 1, 0, 0), (3, 0, 0, 0), 1, 1511, False, "239.255.42.99")
    forged_models = ModelDefinitions((RigidBodyDescription("forged", 1),))
    assert wait_until(lambda: client.model_definitions() is not None)
    with spoofer("127.0.0.1") as attacker:
        for _ in range(5):
            attacker.sendto(encode_server_info(forged_info), client.command_address)
            attacker.sendto(
                encode_packet(MessageId.MODEL_DEF, write_model_definitions(forged_models, V41)),
                client.command_address,
            )
    frames = client.stats().frames
    assert wait_until(lambda: client.stats().frames > frames + 10)
    assert client.version == V41 and client.stats().garbled == 0
    models = client.model_definitions()
    assert models is not None
    description = models.rigid_body(1)
    assert description is not None and description.name == "qbot"
    assert_never_spoofed(client, recorder)
    assert wait_until(lambda: client.stats().foreign >= 10, 5.0)


@pytest.mark.parametrize("resync_frames", [3, 5])
def test_a_frame_999_ahead_stops_real_frames_for_a_bounded_number_of_frames(
    setup: MakeSetup, resync_frames: int
) -> None:
    """Issue 9: one frame numbered 999 ahead (from the server's address) made every real
    frame out of order for 13 s. Now the numbering is adopted again after resync_frames."""
    server, client, recorder, _ = setup(resync_frames=resync_frames)
    before = client.stats()
    with spoofer("127.0.0.1") as jumper:
        bogus = (before.last_frame_number or 0) + 999
        jumper.sendto(spoofed_frame(bogus), client.command_address)
        assert wait_until(lambda: bogus in recorder.numbers(), 2.0)
    assert wait_until(lambda: (s := client.latest_body(1)) is not None and s.frame_number < bogus)
    assert wait_until(lambda: client.stats().resyncs == 1, 5.0)
    stats = client.stats()
    numbers = recorder.numbers()
    after = numbers[numbers.index(bogus) + 1 :]
    assert after and all(n < bogus for n in after) and after == sorted(after)
    # exactly resync_frames - 1 real frames were dropped, the next one was used
    assert stats.out_of_order - before.out_of_order == resync_frames - 1
    assert stats.foreign == 0


def test_sequence_rule() -> None:
    seq = FrameSequence(3)
    assert [seq.admit(n) for n in (10, 11, 13)] == [Verdict.NEW] * 3 and seq.gaps == 1
    assert seq.admit(13) is Verdict.DUPLICATE
    assert seq.admit(12) is Verdict.OUT_OF_ORDER  # one late datagram: dropped
    assert seq.admit(14) is Verdict.NEW
    assert [seq.admit(n) for n in (1014, 15, 16, 17, 18)] == [
        Verdict.NEW, Verdict.OUT_OF_ORDER, Verdict.OUT_OF_ORDER, Verdict.RESYNC, Verdict.NEW,
    ]  # fmt: skip
    assert seq.newest == 18 and seq.resyncs == 1
    # late frames that do not ascend are not a new numbering
    assert [seq.admit(n) for n in (5, 4, 3, 2)] == [Verdict.OUT_OF_ORDER] * 4
    # a restart of Motive (numbering from 0): adopted after three frames
    assert [seq.admit(n) for n in (0, 1, 2)][-1] is Verdict.RESYNC
    with pytest.raises(ValueError):
        FrameSequence(1)


def test_the_daemon_status_shows_the_foreign_datagrams_and_the_config_reaches_the_client(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """Through the factory, as the daemon builds it: natnet.resync_frames and
    natnet.diagnosis_log_period_s have their effect, and the spoofed-datagram counter is in
    the status a `qbotctl status` shows."""
    from drivers.plant import DiffDrivePlant
    from drivers.plant_driver import PlantBase
    from drivers.pose.source import MocapPoseSource
    from drivers.registry import open_pose_source
    from qbotd.config import Config
    from qbotd.control.table_source import open_table
    from qbotd.runtime.daemon import Daemon
    from qbotd.runtime.driver_factory import Drivers, driver_context
    from qbotd.runtime.loop_stats import LoopStats
    from qbotd.runtime.status import StatusBoard

    caplog.set_level(logging.WARNING, logger="drivers.natnet.client")
    server = MotiveServer(lambda: TRUE_POSE, command_port=0, data_port=0)
    server.start()
    config = Config().replace(
        natnet__command_port=server.command_address[1], natnet__data_port=0,
        natnet__resync_frames=4, natnet__rigid_body_id=9, natnet__diagnosis_log_period_s=0.2,
    )  # fmt: skip
    base = PlantBase(DiffDrivePlant(pose=TRUE_POSE))
    source = open_pose_source("natnet:", vars(config.natnet), driver_context(config), base=base)
    try:
        assert isinstance(source, MocapPoseSource)
        client = source._client
        assert isinstance(client, NatNetClient)
        assert wait_until(lambda: client.stats().frames >= 10)
        daemon = Daemon(config, open_table("builtin:circle_r0.5_T9"), base, source)
        board = StatusBoard(daemon, LoopStats(100.0), Drivers(base, source))
        with spoofer() as attacker:
            for _ in range(50):
                attacker.sendto(spoofed_frame(10**6), client.command_address)
        assert wait_until(lambda: board.status().extra["mocap"]["foreign"] == 50, 5.0)
        mocap = board.status().extra["mocap"]
        assert mocap["last_foreign_source"].startswith(f"{SPOOFER_HOST}:")
        assert mocap["rigid_body_id"] == 9 and mocap["rigid_body_ids"] == [1]
        before = client.stats().out_of_order
        with spoofer("127.0.0.1") as jumper:
            jumper.sendto(spoofed_frame((client.stats().last_frame_number or 0) + 999),
                          client.command_address)  # fmt: skip
        assert wait_until(lambda: board.status().extra["mocap"]["resyncs"] == 1, 5.0)
        assert client.stats().out_of_order - before == 4 - 1
        # rate-limited diagnosis every 0.2 s from the client's thread, naming body 9
        assert wait_until(lambda: sum("rigid body 9 is not in the frames" in r.getMessage()
                                      for r in caplog.records) >= 2, 10.0)  # fmt: skip
    finally:
        source.close()
        server.stop()


FLOODERS = 3
FLOODER = """
import socket, sys, time
packet, host, port = bytes.fromhex(sys.argv[1]), sys.argv[2], int(sys.argv[3])
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.bind(("127.0.0.2", 0))
sent, end = 0, time.monotonic() + float(sys.argv[4])
while time.monotonic() < end and sent < 5_000_000:
    for _ in range(100):
        try:
            sock.sendto(packet, (host, port))
            sent += 1
        except OSError:
            pass
print(sent)
"""


@pytest.mark.alone  # its flooders load the machine, and the race is for CPU
@pytest.mark.timing
def test_a_flood_of_foreign_datagrams_does_not_starve_the_pose(setup: MakeSetup) -> None:
    """Processes flood spoofed frames as fast as they can (2e5 to 5e5 a second here).
    Measured on a loaded 2-core machine (load 6 to 10), 6 runs with 2 flooders: the newest
    pose was at most 57 to 119 ms old (p50 8 to 16 ms); before the client read in batches
    of DRAIN_BATCH it was 0.52 to 1.8 s old (it published only once its socket was empty),
    past the 0.5 s mocap timeout. With 3 flooders this test failed 2 runs of 3 without the
    batches (0.59, 0.79 s) and passed 3 of 3 with them; beside the other test workers one
    run with them reached 0.43 s. Whether a flood outpaces the reader depends on the CPU
    each gets: this is a CPU race, run it on its own (timing, alone)."""
    server, client, recorder, _ = setup()
    host, port = client.command_address
    flooders = [
        subprocess.Popen([sys.executable, "-c", FLOODER, spoofed_frame(10**7).hex(), host,
                          str(port), "2.5"], stdout=subprocess.PIPE, text=True)
        for _ in range(FLOODERS)
    ]  # fmt: skip
    try:
        assert wait_until(lambda: client.stats().foreign > 10_000, 10.0)
        ages: list[float] = []
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            sample = client.latest_body(1)
            assert sample is not None
            ages.append(time.monotonic() - sample.received_s)
            time.sleep(0.01)
    finally:
        sent = sum(int(f.communicate(timeout=30)[0] or 0) for f in flooders)
    # the bound that matters: safety.mocap_timeout_s (0.5 s) faults the robot beyond it
    assert sent > 10_000 and max(ages) < 0.5, f"newest pose {max(ages):.3f} s old"
    assert_never_spoofed(client, recorder)
