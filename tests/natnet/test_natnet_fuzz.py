"""Seeded fuzzing: mutated packets make the reader raise NatNetDecodeError and nothing else."""

from __future__ import annotations

import random
import struct
import time

import pytest

from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import decode_packet, encode_packet
from drivers.natnet.models import MarkerSetDescription, ModelDefinitions, RigidBodyDescription
from drivers.natnet.models_codec import write_model_definitions
from drivers.natnet.protocol import SUPPORTED_VERSIONS, MessageId, NatNetDecodeError, NatNetVersion
from tests.natnet.conftest import VECTORS, RandomContent, vector_version

CHUNKS = 4
PACKETS_PER_CHUNK = 25_000  # 100,000 in all


def corpus() -> list[tuple[bytes, NatNetVersion]]:
    packets = [(p.read_bytes(), vector_version(p.name)) for p in sorted(VECTORS.glob("*/*.bin"))]
    content = RandomContent(seed=99)
    for version in SUPPORTED_VERSIONS:
        for _ in range(8):
            packets.append(
                (
                    encode_packet(
                        MessageId.FRAME_OF_DATA, write_frame(content.frame(version), version)
                    ),
                    version,
                )
            )
        body = RigidBodyDescription(
            "qbot",
            1,
            -1,
            (0.0, 0.0, 0.0),
            marker_positions=((0.1, 0.0, 0.0),) if version.at_least(3, 0) else (),
        )
        models = ModelDefinitions((body, MarkerSetDescription("qbot", ("Marker1",))))
        packets.append(
            (encode_packet(MessageId.MODEL_DEF, write_model_definitions(models, version)), version)
        )
    return packets


def mutate(rng: random.Random, data: bytes) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(7)
        pos = rng.randrange(len(buf)) if buf else 0
        if op == 0 and buf:  # flip a bit
            buf[pos] ^= 1 << rng.randrange(8)
        elif op == 1 and buf:  # random byte
            buf[pos] = rng.randrange(256)
        elif op == 2:  # truncate
            del buf[rng.randrange(len(buf) + 1) :]
        elif op == 3:  # insert junk
            buf[pos:pos] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == 4 and buf:  # delete a run
            del buf[pos : pos + rng.randint(1, 8)]
        elif op == 5 and len(buf) >= pos + 4:  # overwrite an int32 with an extreme value
            buf[pos : pos + 4] = struct.pack(
                "<i", rng.choice((-1, 0, 1, 2**31 - 1, -(2**31), rng.randint(0, 300)))
            )
        elif op == 6 and len(buf) >= 2:  # change the message id
            buf[0:2] = struct.pack(
                "<H", rng.choice((0, 1, 2, 3, 4, 5, 7, 8, 10, 12, 13, 14, 100, 999))
            )
    if len(buf) >= 4 and rng.random() < 0.7:  # keep nDataBytes consistent so the parser goes deep
        struct.pack_into("<H", buf, 2, min(len(buf) - 4, 0xFFFF))
    return bytes(buf)


@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_mutated_packets_raise_only_the_codec_error(chunk: int) -> None:
    rng = random.Random(20240 + chunk)
    packets = corpus()
    decoded = rejected = 0
    started = time.perf_counter()
    for _ in range(PACKETS_PER_CHUNK):
        data, version = rng.choice(packets)
        if rng.random() < 0.15:
            version = rng.choice(SUPPORTED_VERSIONS)
        try:
            decode_packet(mutate(rng, data), version)
            decoded += 1
        except NatNetDecodeError:
            rejected += 1
    elapsed = time.perf_counter() - started
    print(
        f"chunk {chunk}: {PACKETS_PER_CHUNK} mutated packets in {elapsed:.2f} s, "
        f"{rejected} rejected, {decoded} decoded"
    )
    assert rejected > PACKETS_PER_CHUNK // 4  # the mutations really do break packets


def test_random_garbage_raises_only_the_codec_error() -> None:
    rng = random.Random(5)
    for _ in range(5000):
        data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 64)))
        try:
            decode_packet(data, rng.choice(SUPPORTED_VERSIONS))
        except NatNetDecodeError:
            pass
