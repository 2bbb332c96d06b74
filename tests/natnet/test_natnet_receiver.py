"""The client's receive path on bytes: the extractor's samples equal the full decoder's (the
on_frame path), and the counters see what they saw before."""

from __future__ import annotations

from drivers.natnet.frame import FrameOfData
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import ServerInfo, encode_packet, encode_server_info
from drivers.natnet.origin import ServerOrigin
from drivers.natnet.protocol import SUPPORTED_VERSIONS, MessageId, NatNetVersion
from drivers.natnet.receiver import Receiver
from drivers.natnet.sequence import FrameSequence
from drivers.natnet.upkeep import Upkeep
from tests.natnet.conftest import RandomContent

SERVER = ("127.0.0.1", 1510)
FRAMES_FROM = ("127.0.0.1", 1511)


def receiver(version: NatNetVersion | None, *, full: bool) -> Receiver:
    seen: list[FrameOfData] = []
    return Receiver(
        ServerOrigin(*SERVER), FrameSequence(), Upkeep(unicast=True, keepalive_period_s=0.5,
                                                       connect_retry_s=1.0),
        forced_version=version, fixed_latency_s=0.01, network_latency_s=0.0005,
        on_frame=(lambda frame, _s: seen.append(frame)) if full else None,
    )  # fmt: skip


def test_fast_and_full_paths_publish_the_same_samples_in_every_version() -> None:
    compared = 0
    for version in SUPPORTED_VERSIONS:
        fast, full = receiver(None, full=False), receiver(None, full=True)
        info = encode_server_info(ServerInfo("Motive", (3, 1, 0, 0), version.parts, 10_000_000,
                                             1511, False, "239.255.42.99"))  # fmt: skip
        content = RandomContent(seed=300 + version.minor)
        for rx in (fast, full):
            rx.datagram(info, len(info), SERVER, 0.0)
            assert rx.version == version
        for n in range(200):
            frame = content.frame(version)
            frame = FrameOfData(n, **{f: getattr(frame, f) for f in (  # ascending numbers
                "rigid_bodies", "labeled_markers", "marker_sets", "timestamp_s",
                "mid_exposure_ticks", "transmit_ticks", "params")})  # fmt: skip
            packet = bytearray(encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, version)))
            for rx in (fast, full):
                bodies = rx.datagram(packet + b"\xff" * 7, len(packet), FRAMES_FROM, 1.0 + n)
                assert bodies is not None
                rx.publish(bodies, 1.0 + n)
            assert fast.latest == full.latest
            compared += bool(fast.latest)
        assert fast.counts == full.counts and fast.upkeep.want_models == full.upkeep.want_models
    assert compared > 100 * len(SUPPORTED_VERSIONS)


def test_the_counters_see_early_garbled_foreign_and_late_frames() -> None:
    v = NatNetVersion(4, 1)
    frame = encode_packet(MessageId.FRAME_OF_DATA, write_frame(FrameOfData(5), v))
    rx = receiver(None, full=False)
    assert rx.datagram(frame, len(frame), FRAMES_FROM, 0.0) is None  # no version yet
    assert rx.counts["early"] == 1
    rx = receiver(v, full=False)
    assert rx.datagram(frame, len(frame), ("10.0.0.9", 1511), 0.0) is None
    assert rx.origin.foreign == 1 and rx.origin.last_foreign == ("10.0.0.9", 1511)
    assert rx.datagram(frame[:-1], len(frame) - 1, FRAMES_FROM, 0.0) is None
    assert rx.counts["garbled"] == 1
    assert rx.datagram(frame, len(frame), FRAMES_FROM, 0.0) is not None
    assert rx.datagram(frame, len(frame), FRAMES_FROM, 0.0) is None  # the same number again
    assert rx.sequence.duplicates == 1 and rx.counts["frames"] == 1
    assert rx.counts["packets"] == 4
