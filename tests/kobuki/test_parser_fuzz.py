"""Seeded parser fuzzing: 100,000 random and mutated streams with intact packets embedded.

No exception may escape and every intact packet must come out, in order. The streams are
short (a few packets each) so the whole run takes seconds.
"""

from __future__ import annotations

import random
import time
from pathlib import Path

from drivers.hal import Pose2D
from drivers.kobuki.commands import BaseControl, GetControllerGain, GpOutput, encode_packet
from drivers.kobuki.feedback import Udid, Version, encode_feedback
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import frame
from drivers.kobuki.sensors import SensorState, SensorSynth, with_replies
from drivers.plant import PlantState

STREAMS = 100_000
SEED = 20260613
# After the stream the line goes on (the base streams forever): idle bytes settle any
# candidate still waiting for its declared length.
TAIL = bytes(260)


def packet_pool(vectors_dir: Path, rng: random.Random) -> list[bytes]:
    pool = [(vectors_dir / f"tortuga_feedback_{i}.bin").read_bytes() for i in (1, 2, 3)]
    pool.append((vectors_dir / "kobuki_interface_feedback.bin").read_bytes())
    start = PlantState(0.0, Pose2D(0, 0, 0), 0.0, 0.0, 0.0, 0.0)
    synth = SensorSynth(start, seed=5, plant_wheel_base_m=0.235)
    for k in range(300):
        state = PlantState(k * 0.02, Pose2D(0, 0, rng.uniform(-9, 9)), rng.uniform(-50, 50),
                           rng.uniform(-50, 50), rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7))
        sensors = SensorState(bumper=rng.randrange(8), cliff=rng.randrange(8),
                              battery_v=rng.uniform(12, 17))
        packet = synth.packet(state, sensors, 20)
        if k % 10 == 0:
            packet = with_replies(packet, hardware_version=Version(1, 0, 4),
                                  firmware_version=Version(1, 2, 0), udid=Udid(1, 2, 3))
        payload = encode_feedback(packet)
        if k % 7 == 0:  # AA 55 inside a payload (the GPI spare word)
            payload = payload.replace(b"\xf0\x0f\x00\x00", b"\xaa\x55\x00\x00")
        pool.append(frame(payload))
    for _ in range(100):
        pool.append(encode_packet(BaseControl(rng.randint(-32768, 32767),
                                              rng.randint(-32768, 32767))))
    pool += [encode_packet(GetControllerGain()), encode_packet(GpOutput(0x55AA))]
    return pool


def noise(rng: random.Random, pool: list[bytes]) -> bytes:
    """One segment that is not an intact packet."""
    kind = rng.randrange(6)
    if kind == 0:
        return rng.randbytes(rng.randrange(1, 40))
    if kind == 1:  # a false header with a random length and a little data
        return b"\xaa\x55" + rng.randbytes(1 + rng.randrange(12))
    if kind == 2:  # a truncated packet (partial read, replug)
        p = rng.choice(pool)
        return p[: rng.randrange(1, len(p))]
    if kind == 3:  # one corrupted byte (payload, length or checksum)
        corrupted = bytearray(rng.choice(pool))
        i = rng.randrange(2, len(corrupted))
        corrupted[i] ^= rng.randrange(1, 256)
        return bytes(corrupted)
    if kind == 4:
        return b"\xaa" * rng.randrange(1, 4) + b"\x55\xaa"
    dropped = bytearray(rng.choice(pool))  # a dropped byte in the middle
    del dropped[rng.randrange(2, len(dropped))]
    return bytes(dropped)


def test_fuzz_every_intact_packet_is_recovered(vectors_dir: Path) -> None:
    rng = random.Random(SEED)
    pool = packet_pool(vectors_dir, rng)
    started = time.perf_counter()
    recovered = embedded = 0
    for n in range(STREAMS):
        segments: list[bytes] = []
        expected: list[bytes] = []
        for _ in range(rng.randrange(1, 4)):
            for _ in range(rng.randrange(0, 3)):
                segments.append(noise(rng, pool))
            packet = rng.choice(pool)
            segments.append(packet)
            expected.append(packet[3:-1])
        if rng.random() < 0.5:
            segments.append(noise(rng, pool))
        stream = b"".join(segments) + TAIL
        parser = PacketParser()
        if n % 8 == 0:  # partial reads of random sizes
            got: list[bytes] = []
            i = 0
            while i < len(stream):
                step = rng.randrange(1, 64)
                got += parser.feed(stream[i : i + step])
                i += step
        else:
            got = parser.feed(stream)
        it = iter(got)
        missing = [p for p in expected if not any(g == p for g in it)]
        assert not missing, f"stream {n}: lost {len(missing)} intact packet(s): {stream.hex()}"
        embedded += len(expected)
        recovered += len(expected) - len(missing)
    elapsed = time.perf_counter() - started
    print(f"\nfuzz: {STREAMS} streams, {embedded} intact packets recovered in {elapsed:.1f} s")
    assert recovered == embedded


def test_fuzz_pure_noise_never_raises() -> None:
    rng = random.Random(SEED + 1)
    parser = PacketParser()
    for _ in range(2000):
        parser.feed(rng.randbytes(rng.randrange(0, 600)))
    stats = parser.stats()
    assert stats.garbage_bytes > 0


def test_parser_throughput(vectors_dir: Path) -> None:
    stream = (vectors_dir / "tortuga_stream.bin").read_bytes() * 2000
    parser = PacketParser()
    started = time.perf_counter()
    count = 0
    for i in range(0, len(stream), 4096):
        count += len(parser.feed(stream[i : i + 4096]))
    elapsed = time.perf_counter() - started
    print(f"\nparser: {count / elapsed:,.0f} packets/s ({count} packets in {elapsed:.3f} s)")
    assert count == 6000
    assert count / elapsed > 1000  # 20x the 50 Hz the base sends, even on a loaded machine
