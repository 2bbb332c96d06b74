"""Seeded malformed command payloads: every case breaks the schema, so none may be obeyed."""

from __future__ import annotations

import math
import random
from collections.abc import Iterator

import msgpack

VERBS = ("start", "stop", "load")
# Key chunks that are not verbs (no wildcards or '$': those would not be one concrete key).
BAD_VERBS = ("go", "START", "Stop", "start/now", "reset", "stop2", "load_", "cmd", "estop")
_MAP_FIRST_BYTES = frozenset({0xDE, 0xDF, *range(0x80, 0x90)})


def _junk(rng: random.Random, depth: int = 0) -> object:
    pick = rng.randrange(8 if depth < 2 else 7)
    if pick == 0:
        return rng.randint(-(2**63), 2**64 - 1)
    if pick == 1:
        return rng.uniform(-1e9, 1e9)
    if pick == 2:
        return rng.choice([math.nan, math.inf, -math.inf])
    if pick == 3:
        return rng.choice([None, True, False])
    if pick == 4:
        return "".join(chr(rng.randint(1, 0x2FFF)) for _ in range(rng.randint(0, 10)))
    if pick == 5:
        return rng.randbytes(rng.randint(0, 10))
    if pick == 6:
        return rng.choice(["start", "stop", "table", "x0", "builtin:circle_r0.5_T9"])
    return [_junk(rng, depth + 1) for _ in range(rng.randint(0, 4))]


def _bad_map(rng: random.Random, verb: str) -> dict[object, object]:
    """A map with at least one violation that makes it invalid for ``verb``."""
    body: dict[object, object] = {}
    if verb != "stop" and rng.random() < 0.5:
        body["table"] = "builtin:circle_r0.5_T9"  # valid on its own: the violation is elsewhere
    kind = rng.randrange(5)
    if kind == 0:
        body[rng.choice(["force", "speed", "tabel", "X0", "x" + str(rng.randint(0, 999))])] = _junk(
            rng
        )  # unknown field
    elif kind == 1:
        body[rng.choice([1, -7, 2.5, None, True, b"table"])] = _junk(rng)  # non-string key
    elif kind == 2 and verb != "stop":
        body["table"] = rng.choice([5, 1.5, None, True, b"builtin:x", [], {}, "", "a\x00b"])
    elif kind == 3 and verb == "start":
        body["check_x0"] = rng.choice([0, 1, "yes", None, 1.0, [], b"\x01"])
    elif kind == 4 and verb == "start":
        x0: list[object] = [rng.uniform(-1, 1) for _ in range(3)]
        x0[rng.randrange(3)] = rng.choice([math.nan, math.inf, "0", None, True, [], b""])
        body["x0"] = rng.choice([x0, x0[:2], [*x0, 0.0], "0.4,0,1.57", 3.0, {}])
    elif verb == "load":
        body.pop("table", None)  # the required field is missing
        body["tables"] = "builtin:circle_r0.5_T9"
    else:
        body["now"] = True  # stop takes no fields; start has no field 'now'
    return body


def _random_bytes(rng: random.Random) -> bytes:
    data = bytearray(rng.randbytes(rng.randint(1, 64)))
    while data[0] in _MAP_FIRST_BYTES:  # a leading map could decode to an empty, valid map
        data[0] = rng.randrange(256)
    return bytes(data)


def malformed_commands(seed: int, count: int) -> Iterator[tuple[str, bytes]]:
    """``count`` (verb, payload) pairs, each invalid: bad bytes, non-maps, bad fields,
    truncated or padded maps, oversized payloads, unknown verbs."""
    rng = random.Random(seed)
    valid = msgpack.packb({"table": "builtin:circle_r0.5_T9"}, use_bin_type=True)
    for _ in range(count):
        verb = rng.choice(VERBS)
        kind = rng.randrange(7)
        if kind == 0:
            payload = _random_bytes(rng)
        elif kind == 1:
            value = _junk(rng)
            payload = msgpack.packb(value, use_bin_type=True)
        elif kind in (2, 3):
            payload = msgpack.packb(_bad_map(rng, verb), use_bin_type=True)
        elif kind == 4:
            verb = rng.choice(["start", "load"])
            cut = rng.randrange(1, len(valid))
            payload = (
                valid[:cut] if rng.random() < 0.5 else valid + rng.randbytes(rng.randint(1, 8))
            )
        elif kind == 5:
            body = {"table": "p" * rng.randint(5000, 9000)}
            payload = msgpack.packb(body, use_bin_type=True)  # over the 4096-byte limit
        else:
            verb = rng.choice(BAD_VERBS)
            payload = rng.choice([b"", msgpack.packb({}), valid])
        yield verb, payload
