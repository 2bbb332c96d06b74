"""The rigid-body extractor against the full decoder: random frames of every version,
mutated packets, garbage, and the benchmark's frames."""

from __future__ import annotations

import json
import random
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.natnet.bench import bench_frame, decode_rates
from drivers.natnet.frame import FrameOfData
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import decode_packet, encode_packet
from drivers.natnet.protocol import SUPPORTED_VERSIONS, MessageId, NatNetDecodeError, NatNetVersion
from drivers.natnet.rigidbodies import BodyFrame, extractor_for
from tests.natnet.conftest import RandomContent
from tests.natnet.test_natnet_fuzz import corpus, mutate

FRAMES_PER_VERSION = 400  # x 12 versions


def same(a: object, b: object) -> bool:
    """Equal, a NaN equal to a NaN (mutated bytes make NaNs) and tuples item by item."""
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return a == b or (a != a and b != b)  # noqa: PLR0124


def assert_same(fast: BodyFrame, full: FrameOfData) -> None:
    """Every value the client reads from a frame is the full decoder's."""
    assert fast.frame_number == full.frame_number
    assert same(fast.timestamp_s, full.timestamp_s)
    assert fast.mid_exposure_ticks == full.mid_exposure_ticks
    assert fast.transmit_ticks == full.transmit_ticks
    assert fast.params == full.params
    assert len(fast.bodies) == len(full.rigid_bodies)
    for record, body in zip(fast.bodies, full.rigid_bodies, strict=True):
        assert record[0] == body.id
        assert same(record[1:4], body.position)
        assert same(record[4:8], body.orientation)
        assert same(record[8], body.mean_error)
        assert bool(record[9] & 1) == body.tracking_valid


def packet_of(frame: FrameOfData, version: NatNetVersion) -> bytes:
    return encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, version))


def test_seeded_random_frames_of_every_version_match_the_full_decoder() -> None:
    compared = with_bodies = 0
    for version in SUPPORTED_VERSIONS:
        content = RandomContent(seed=7000 + version.major * 100 + version.minor)
        extractor = extractor_for(version)
        for _ in range(FRAMES_PER_VERSION):
            packet = packet_of(content.frame(version), version)
            full = decode_packet(packet, version)
            assert isinstance(full, FrameOfData)
            assert_same(extractor.from_packet(packet, len(packet)), full)
            compared += 1
            with_bodies += bool(full.rigid_bodies)
    assert compared == FRAMES_PER_VERSION * len(SUPPORTED_VERSIONS)
    assert with_bodies >= compared // 2  # about three in four frames carry 1 to 3 bodies


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), version=st.sampled_from(SUPPORTED_VERSIONS),
       stale=st.binary(max_size=64))  # fmt: skip
def test_hypothesis_frames_match_the_full_decoder(
    seed: int, version: NatNetVersion, stale: bytes
) -> None:
    """Also from a reused receive buffer: bytes after the datagram's length are ignored."""
    packet = packet_of(RandomContent(seed).frame(version), version)
    full = decode_packet(packet, version)
    assert isinstance(full, FrameOfData)
    extractor = extractor_for(version)
    assert_same(extractor.from_packet(packet, len(packet)), full)
    assert_same(extractor.from_packet(bytearray(packet + stale), len(packet)), full)


@pytest.mark.parametrize("chunk", range(2))
def test_mutated_packets_raise_only_the_codec_error_and_agree_when_both_accept(
    chunk: int,
) -> None:
    rng = random.Random(4100 + chunk)
    packets = [(data, v) for data, v in corpus() if data[:2] == b"\x07\x00"]
    outcomes = {"both": 0, "fast only": 0, "neither": 0}
    for _ in range(20_000):
        data, version = rng.choice(packets)
        if rng.random() < 0.15:
            version = rng.choice(SUPPORTED_VERSIONS)
        mutated = mutate(rng, data)
        try:
            fast: BodyFrame | None = extractor_for(version).from_packet(mutated, len(mutated))
        except NatNetDecodeError:
            fast = None
        try:
            full = decode_packet(mutated, version)
        except NatNetDecodeError:
            full = None
        if isinstance(full, FrameOfData):
            # what the full decoder accepts, the extractor accepts with the same values
            assert fast is not None, mutated.hex()
            assert_same(fast, full)
            outcomes["both"] += 1
        elif fast is not None:  # 4.1+ skips sections by size: their insides go unchecked
            outcomes["fast only"] += 1
        else:
            outcomes["neither"] += 1
    assert outcomes["neither"] > 5_000 and outcomes["both"] > 500, outcomes


def test_random_garbage_raises_only_the_codec_error() -> None:
    rng = random.Random(11)
    for _ in range(5000):
        data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 80)))
        if rng.random() < 0.5 and len(data) >= 4:
            data = b"\x07\x00" + (len(data) - 4).to_bytes(2, "little") + data[4:]
        extractor = extractor_for(rng.choice(SUPPORTED_VERSIONS))
        try:
            extractor.from_packet(data, rng.randint(0, len(data) + 2))
        except NatNetDecodeError:
            pass


def test_other_messages_and_old_versions_are_refused_with_the_codec_error() -> None:
    extractor = extractor_for(NatNetVersion(4, 1))
    keep_alive = encode_packet(MessageId.KEEP_ALIVE)
    with pytest.raises(NatNetDecodeError, match="not a frame"):
        extractor.from_packet(keep_alive, len(keep_alive))
    with pytest.raises(NatNetDecodeError, match="2.5 or newer"):
        extractor_for(NatNetVersion(2, 4))


def test_the_benchmark_frames_hold_what_they_say() -> None:
    for bodies in (1, 10):
        full = decode_packet(bench_frame(bodies), NatNetVersion(4, 1))
        assert isinstance(full, FrameOfData)
        assert len(full.rigid_bodies) == bodies
        assert len(full.labeled_markers) == 4 * bodies
        assert sum(len(s.markers) for s in full.marker_sets) == 4 * bodies
        packet = bench_frame(bodies)
        assert_same(extractor_for(NatNetVersion(4, 1)).from_packet(packet, len(packet)), full)


@pytest.mark.timing
def test_the_extractor_is_not_slower_than_the_full_decoder() -> None:
    """A sanity bound only (measured 7 to 11x for 1 body, 22 to 33x for 10, six runs on a
    loaded 2-core machine; the figures themselves are the benchmark's)."""
    result = decode_rates(0.4)
    assert result.ratio_1_body > 1.0 and result.ratio_10_body > 1.0, result


def test_the_benchmark_cli_prints_one_json_object() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "drivers.natnet.bench", "--seconds", "0.2", "--json"],
        capture_output=True, text=True, timeout=60, check=True,
    ).stdout  # fmt: skip
    fields = json.loads(out)
    assert set(fields) == {"full_1_body_hz", "fast_1_body_hz", "full_10_body_hz",
                           "fast_10_body_hz", "ratio_1_body", "ratio_10_body", "seconds"}  # fmt: skip
    assert all(value > 0 for value in fields.values())
