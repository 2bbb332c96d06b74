"""Kobuki feedback decode rates, the driver's path beside a plain struct decoder.

``decode_rates()`` runs, on the same stream of simulated-firmware packets, what the
driver's reader does per packet (parser, learned-layout decode, tracker with odometry
and events, stop confirmation), the full decode of every packet (what packets of no
learned layout take), and a plain decoder: header, checksum, and one precompiled Struct
per sub-payload into tuples. ``python -m drivers.kobuki.bench [--json]`` prints them.
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Final

from drivers.hal import Pose2D
from drivers.kobuki.feedback import encode_feedback
from drivers.kobuki.odometry import OdometryIntegrator
from drivers.kobuki.parser import PacketParser
from drivers.kobuki.protocol import checksum, frame
from drivers.kobuki.sensors import SensorState, SensorSynth
from drivers.kobuki.standstill import Standstill
from drivers.kobuki.tracker import FeedbackTracker
from drivers.plant import PlantState

__all__ = ["KobukiDecodeBench", "decode_rates", "main"]

_PLAIN: Final = {
    1: struct.Struct("<HBBBHHbbBBBB"), 3: struct.Struct("<BBB"), 4: struct.Struct("<hh3x"),
    5: struct.Struct("<HHH"), 6: struct.Struct("<BB"), 16: struct.Struct("<H4HHHH"),
}
_GYRO_SAMPLE: Final = struct.Struct("<hhh")
_STREAM_PACKETS: Final = 250  # five seconds of feedback, so each run sees its variety
_SLICES: Final = 5  # turns each decoder takes


@dataclass(frozen=True, slots=True)
class KobukiDecodeBench:
    """Packets decoded per second of one core (the best pass of each).

    driver_pps: the driver's per-packet path; full_decode_pps: the same through the full
    decoder (no learned layout); plain_pps: a plain precompiled-struct decoder of the same
    packets; ratio: plain_pps / driver_pps (how many times the driver's path costs the
    plain one)."""

    driver_pps: float
    full_decode_pps: float
    plain_pps: float
    ratio: float
    packet_bytes: int


def plain_decode(packet: bytes) -> dict[int, tuple[object, ...]] | None:
    """Header, length and checksum checked, then every known sub-payload unpacked by its
    precompiled Struct; None for a bad packet."""
    if packet[:2] != b"\xaa\x55" or checksum(packet[2:]) != 0:
        return None
    end = 3 + packet[2]
    out: dict[int, tuple[object, ...]] = {}
    i = 3
    while i < end:
        sub_id, size = packet[i], packet[i + 1]
        layout = _PLAIN.get(sub_id)
        if layout is not None and layout.size == size:
            out[sub_id] = layout.unpack_from(packet, i + 2)
        elif sub_id == 13:
            out[sub_id] = tuple(_GYRO_SAMPLE.iter_unpack(packet[i + 4 : i + 2 + size]))
        i += 2 + size
    return out


def _stream() -> list[bytes]:
    start = PlantState(0.0, Pose2D(0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0.0)
    synth = SensorSynth(start, seed=1, plant_wheel_base_m=0.23)
    out = []
    for k in range(_STREAM_PACKETS):
        t = 0.02 * k
        state = PlantState(t, Pose2D(0.0, 0.0, 0.3 * t), 0.2 * t, 0.25 * t, 0.2, 0.25)
        out.append(frame(encode_feedback(synth.packet(state, SensorState(), 20))))
    return out


def _driver_path(max_layouts: int) -> Callable[[bytes, float], object]:
    parser = PacketParser()
    tracker = FeedbackTracker(OdometryIntegrator(), max_events=1000, max_layouts=max_layouts)
    standstill = Standstill()
    standstill.arm(0.0)

    def run(packet: bytes, now: float) -> object:
        basic = None
        for payload in parser.feed(packet):
            basic = tracker.absorb(payload, now)
            if basic is not None:
                standstill.update_values(basic, now)
        tracker.drain_events()
        return basic

    return run


def _rate(step: Callable[[bytes, float], object], stream: Sequence[bytes],
          seconds: float) -> float:
    """Packets a second through ``step``, one pass over ``stream`` at a time for about
    ``seconds``; the rate of the fastest pass (the one least disturbed by other work)."""
    best_s = float("inf")
    now = 0.0
    deadline = time.perf_counter() + seconds
    while True:
        started = time.perf_counter()
        for packet in stream:
            now += 0.02
            step(packet, now)
        ended = time.perf_counter()
        best_s = min(best_s, ended - started)
        if ended >= deadline:
            return len(stream) / best_s


def decode_rates(seconds: float = 1.0) -> KobukiDecodeBench:
    """Decode rates over about ``seconds`` in all, the three decoders taking turns in
    short slices (so a burst of load elsewhere hits them alike), in this thread."""
    if not seconds > 0.0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    stream = _stream()
    steps = (_driver_path(16), _driver_path(0), lambda packet, _now: plain_decode(packet))
    slice_s = seconds / (3 * _SLICES)
    rates = [0.0, 0.0, 0.0]
    for _ in range(_SLICES):
        for i, step in enumerate(steps):
            rates[i] = max(rates[i], _rate(step, stream, slice_s))
    driver, full, plain = rates
    return KobukiDecodeBench(driver, full, plain, plain / driver, len(stream[0]))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m drivers.kobuki.bench",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="run time (default 1)")
    parser.add_argument("--json", action="store_true", help="one JSON object")
    args = parser.parse_args(argv)
    if not args.seconds > 0.0:
        parser.error("--seconds must be > 0")
    result = decode_rates(args.seconds)
    if args.json:
        print(json.dumps(asdict(result)))
    else:
        print(f"Kobuki feedback decode ({result.packet_bytes}-byte packets, packets/s):")
        print(f"  driver path     {result.driver_pps:10.0f}")
        print(f"  full decode     {result.full_decode_pps:10.0f}")
        print(f"  plain struct    {result.plain_pps:10.0f}")
        print(f"  driver / plain  {result.ratio:10.2f} x the plain decoder's cost")
    return 0


if __name__ == "__main__":
    sys.exit(main())
