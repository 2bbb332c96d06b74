"""Seeded fuzz of command payloads over real zenoh sessions to the real daemon on the plant:
every one refused, nothing moves."""

from __future__ import annotations

import math
import random
from collections.abc import Callable

import msgpack

from qbotd.telemetry import QbotClient
from qbotd.telemetry.commands import decode_reply
from tests.telemetry.live import TABLE, LiveDaemon

SEED = 20240611
CASES = 900  # within the command burst (1000): none is refused for its rate
VERBS = ["start", "stop", "load"]
MAP_FIRST_BYTES = {0xDE, 0xDF, *range(0x80, 0x90)}


def junk(rng: random.Random, depth: int = 0) -> object:
    choices: list[Callable[[], object]] = [
        lambda: rng.randint(-(2**63), 2**64 - 1),
        lambda: rng.random() * 1e6,
        lambda: rng.choice([math.nan, math.inf, -math.inf]),
        lambda: None,
        lambda: rng.choice([True, False]),
        lambda: "".join(chr(rng.randint(32, 0x2FFF)) for _ in range(rng.randint(0, 12))),
        lambda: rng.randbytes(rng.randint(0, 12)),
    ]
    if depth < 3:
        choices.append(lambda: [junk(rng, depth + 1) for _ in range(rng.randint(0, 4))])
    return rng.choice(choices)()


def random_bytes(rng: random.Random) -> bytes:
    data = rng.randbytes(rng.randint(1, 48))
    while data[0] in MAP_FIRST_BYTES:
        data = bytes([rng.randint(0, 255)]) + data[1:]
    return data


def wrong_shape_map(rng: random.Random, verb: str) -> dict[object, object]:
    """A map with at least one violation for ``verb``, chosen so it can never be valid."""
    body: dict[object, object] = {}
    if verb in ("start", "load") and rng.random() < 0.5:
        body["table"] = "/tmp/t.npz"
    kind = rng.randrange(6 if verb == "start" else 4)
    if kind == 0:
        body["x" + str(rng.randint(0, 10**6))] = junk(rng)  # unknown field
    elif kind == 1:
        body[rng.choice([1, -3, 2.5, None, True, b"table"])] = junk(rng)  # non-str key
    elif kind == 2 and verb != "stop":
        body["table"] = rng.choice([5, 1.0, None, True, b"/tmp/t", [], "", "a\x00b"])
    elif kind == 2 or kind == 3:
        if verb == "load":
            body.pop("table", None)  # missing required field
        else:
            body["force"] = True
    elif kind == 4:
        body["check_x0"] = rng.choice([0, 1, "yes", None, 1.0, []])
    else:
        bad: list[object] = [rng.random(), rng.random(), rng.random()]
        bad[rng.randrange(3)] = rng.choice([math.nan, math.inf, "0", None, True, []])
        body["x0"] = rng.choice([bad, bad[:2], [*bad, 0.0], "0,0,0", 3.0])
    return body


def cases(rng: random.Random, n: int) -> list[tuple[str, bytes]]:
    out: list[tuple[str, bytes]] = []
    while len(out) < n:
        verb = rng.choice(VERBS)
        kind = rng.randrange(5)
        if kind == 0:
            payload = random_bytes(rng)
        elif kind == 1:
            payload = msgpack.packb(junk(rng), use_bin_type=True)
        elif kind == 2:
            payload = msgpack.packb(wrong_shape_map(rng, verb), use_bin_type=True)
        elif kind == 3:
            valid = msgpack.packb({"table": "/tmp/valid.npz"}, use_bin_type=True)
            cut = rng.randrange(1, len(valid))
            payload = (
                valid[:cut] if rng.random() < 0.5 else valid + rng.randbytes(rng.randint(1, 4))
            )
            verb = rng.choice(["start", "load"])
        else:
            verb = rng.choice(["go", "START", "start/now", "reset", "", "stop2"]) or "x"
            payload = rng.choice([b"", msgpack.packb({})])
        out.append((verb, payload))
    return out


def test_fuzzed_payloads_are_refused_and_never_move(
    daemon: LiveDaemon, client: QbotClient
) -> None:
    before = client.status("qbot")["telemetry"]
    assert client.command("qbot", "load", {"table": TABLE}).ok
    assert daemon.mode == "idle" and daemon.daemon.runs == 0  # a valid start would run it
    kinds = daemon.tap.kinds()

    rng = random.Random(SEED)
    for verb, payload in cases(rng, CASES):
        reply = decode_reply(client.command_raw("qbot", verb, payload))
        assert not reply.ok, (verb, payload)
        assert isinstance(reply.error, str) and reply.error
    assert daemon.mode == "idle" and daemon.daemon.runs == 0
    assert daemon.tap.kinds() == kinds  # no start, no stop, no event at all
    after = client.status("qbot")["telemetry"]
    assert after["commands_rejected"] - before["commands_rejected"] == CASES
    assert after["commands_handled"] - before["commands_handled"] == 1
    assert after["commands_rate_limited"] == before["commands_rate_limited"]
