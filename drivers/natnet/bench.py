"""NatNet decode rates: the full decoder (the client's path before issue 10) against the
rigid-body extractor, on a 1-body frame and a 10-body, 40-marker NatNet 4.1 frame.

``python -m drivers.natnet.bench [--seconds S] [--json]`` prints them; the lead's benchmark
command calls ``decode_rates``. The 10-body frame is what Motive streams for ten 4-marker
rigid bodies: one marker set per body (its 4 markers), 10 rigid bodies, 40 labeled markers.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from drivers.natnet.frame import FrameOfData, LabeledMarker, MarkerSet, RigidBody
from drivers.natnet.frame_codec import write_frame
from drivers.natnet.messages import decode_packet, encode_packet
from drivers.natnet.protocol import MessageId, NatNetVersion
from drivers.natnet.rigidbodies import extractor_for

__all__ = ["NatNetDecodeBench", "bench_frame", "decode_rates", "main"]

V41 = NatNetVersion(4, 1)
MARKERS_PER_BODY = 4


@dataclass(frozen=True, slots=True)
class NatNetDecodeBench:
    """Frames decoded per second (one thread, back to back) and fast-over-full ratios."""

    full_1_body_hz: float
    fast_1_body_hz: float
    full_10_body_hz: float
    fast_10_body_hz: float
    ratio_1_body: float
    ratio_10_body: float
    seconds: float


def bench_frame(bodies: int, version: NatNetVersion = V41) -> bytes:
    """A whole NAT_FRAMEOFDATA packet with ``bodies`` 4-marker rigid bodies, their marker
    sets and their labeled markers (as Motive streams them), all timestamps set."""
    sets, rigid, markers = [], [], []
    for b in range(bodies):
        at = (0.1 * b, 0.12, -0.2 * b)
        points = tuple((at[0] + 0.01 * m, at[1], at[2] - 0.01 * m) for m in range(MARKERS_PER_BODY))
        sets.append(MarkerSet(f"body{b + 1}", points))
        rigid.append(RigidBody(b + 1, at, (0.0, 0.3826834, 0.0, 0.9238795), 0.0002, 1))
        for m, point in enumerate(points):
            markers.append(LabeledMarker((b + 1) << 16 | (m + 1), point, 0.014, 0x10, 0.0001))
    frame = FrameOfData(
        123456, marker_sets=tuple(sets), rigid_bodies=tuple(rigid),
        labeled_markers=tuple(markers), timestamp_s=1028.75, mid_exposure_ticks=10_287_500_000,
        data_received_ticks=10_287_530_000, transmit_ticks=10_287_550_000,
        precision_s=1_700_001_028, precision_fraction=1 << 31, params=0, version=version,
    )  # fmt: skip
    return encode_packet(MessageId.FRAME_OF_DATA, write_frame(frame, version))


def _rate_hz(decode: Callable[[], object], seconds: float) -> float:
    """Calls per second of ``decode`` over about ``seconds`` (batches of 200)."""
    done = 0
    started = time.perf_counter()
    deadline = started + seconds
    while True:
        for _ in range(200):
            decode()
        done += 200
        now = time.perf_counter()
        if now >= deadline:
            return done / (now - started)


def decode_rates(seconds: float = 1.0) -> NatNetDecodeBench:
    """Measure the four rates, ``seconds / 4`` each (not less than 0.05 s)."""
    each_s = max(0.05, seconds / 4.0)
    rates: dict[int, tuple[float, float]] = {}
    fast = extractor_for(V41)
    for bodies in (1, 10):
        packet = bench_frame(bodies)
        full_hz = _rate_hz(partial(decode_packet, packet, V41), each_s)
        fast_hz = _rate_hz(partial(fast.from_packet, packet, len(packet)), each_s)
        rates[bodies] = (full_hz, fast_hz)
    (f1, x1), (f10, x10) = rates[1], rates[10]
    return NatNetDecodeBench(f1, x1, f10, x10, x1 / f1, x10 / f10, 4 * each_s)


def main(argv: list[str] | None = None) -> int:
    """CLI: print the rates (one JSON object with --json)."""
    parser = argparse.ArgumentParser(prog="python -m drivers.natnet.bench", description=__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="total measuring time, s")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args(argv)
    result = decode_rates(args.seconds)
    if args.json:
        print(json.dumps(dataclasses.asdict(result)))
        return 0
    print("NatNet 4.1 frame decode, frames/s (full decoder = the client before issue 10):")
    rows = (
        ("1 body", result.full_1_body_hz, result.fast_1_body_hz, result.ratio_1_body),
        ("10 bodies, 40 markers", result.full_10_body_hz, result.fast_10_body_hz,
         result.ratio_10_body),
    )  # fmt: skip
    for name, full_hz, fast_hz, ratio in rows:
        print(f"  {name:<22} full {full_hz:9.0f}   fast {fast_hz:9.0f}   x{ratio:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
