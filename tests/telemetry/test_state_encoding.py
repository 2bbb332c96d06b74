"""The precompiled state encoder writes the very bytes of the reference msgpack encoder."""

from __future__ import annotations

import math
import random
import struct

import msgpack
import numpy as np

from qbotd.control.modes import Mode
from qbotd.runtime.records import TickRecord
from qbotd.telemetry.schema import decode_state, encode_tick
from qbotd.telemetry.stateenc import encode_state

SEQ_EDGES = [0, 1, 127, 128, 255, 256, 65535, 65536, 2**32 - 1, 2**32, 2**63 - 1, 2**64 - 1]
SPECIAL = [0.0, -0.0, math.nan, -math.nan, math.inf, -math.inf, 5e-324, 1.7976931348623157e308]


def rand_float(rng: random.Random) -> float:
    pick = rng.random()
    if pick < 0.1:
        return rng.choice(SPECIAL)
    if pick < 0.2:  # any bit pattern, NaN payloads included
        value: float = struct.unpack(">d", rng.randbytes(8))[0]
        return value
    if pick < 0.3:
        return float(np.float64(rng.gauss(0.0, 1.0)))  # the gains are numpy scalars
    return rng.uniform(-10.0, 10.0)


def rand_tick(rng: random.Random) -> TickRecord:
    def f() -> float:
        return rand_float(rng)

    modes = [m.value for m in Mode] + ["", "x" * 31, "y" * 32, "é" * 20, "z" * 300]
    return TickRecord(
        seq=rng.choice(SEQ_EDGES) if rng.random() < 0.3 else rng.randrange(2**40),
        t_s=f(), stamp_s=f(), pose=(f(), f(), f()), nominal=(f(), f(), f()),
        error=(f(), f(), f()), u=(f(), f()), mode=rng.choice(modes),
        gains=(f(), f(), f(), f(), f(), f()),
        pose_age_s=rng.choice([math.nan, math.inf, f()]), lateness_s=f(), compute_s=f(),
        pose_measured=(f(), f(), f()),
    )  # fmt: skip


def test_fast_encoder_matches_the_reference_byte_for_byte() -> None:
    rng = random.Random(1010)
    for _ in range(20_000):
        rec = rand_tick(rng)
        assert encode_state(rec) == encode_tick(rec), rec


def test_numpy_gains_and_a_daemon_like_tick_decode_as_documented() -> None:
    g = np.arange(6, dtype=np.float64).reshape(2, 3) * 0.5
    rec = TickRecord(
        seq=7, t_s=1.25, stamp_s=123.5, pose=(0.4, 0.0, 1.5), nominal=(0.41, 0.0, 1.57),
        error=(-0.01, 0.0, -0.07), u=(0.35, 0.7), mode="running",
        gains=(g[0, 0], g[0, 1], g[0, 2], g[1, 0], g[1, 1], g[1, 2]),
        pose_age_s=math.nan, lateness_s=1e-4, compute_s=3e-4, pose_measured=(0.401, 0.0, 1.49),
    )  # fmt: skip
    payload = encode_state(rec)
    assert payload == encode_tick(rec)
    msg = msgpack.unpackb(payload)
    assert list(msg) == ["seq", "t", "stamp", "pose", "nominal", "error", "u", "mode", "gains",
                         "pose_age", "lateness", "compute", "pose_measured"]  # fmt: skip
    assert msg["pose_measured"] == [0.401, 0.0, 1.49]
    assert msg["pose_age"] is None and msg["gains"] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert decode_state(payload).u == (0.35, 0.7)
