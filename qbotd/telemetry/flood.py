"""A command flood against a running daemon, beside its loop's tick rate; the peer session
and the status query the telemetry benchmarks share (``qbotd.telemetry.bench``).

``command_flood`` sends commands at a fixed rate (valid starts, garbage payloads, unknown
verbs, invalid loads), counts the daemon's ticks from its state messages meanwhile and
reads its overruns from its status before and after. Given the trajectory time its run
ends at (``end_t_s``), it fits its window into what is left of the run, so the status
after the flood still finds the run going: on a starved machine the phases before it take
longer than their windows, and that status waits behind the flood's own queries.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import msgpack
import zenoh

from qbotd.telemetry.commands import decode_reply
from qbotd.telemetry.keys import RobotKeys

__all__ = ["FLOOD_MIX", "RATE_LIMITED", "CommandFlood", "FloodError", "command_flood",
           "fitted_seconds", "session_to", "status_of"]  # fmt: skip

# What the flood needs of the run after its window: the status query after it, answered
# within milliseconds on a quiet machine. On a starved one it may come later or never (then
# the overruns are unknown; the tick rate comes from the states anyway), so a longer tail
# would only take more of a short run from the flood (1.5 s left a bench test's 11 s job
# too little for its 1 s flood).
FLOOD_TAIL_S: Final = 1.0
MIN_FLOOD_S: Final = 0.5
_OVER: Final = frozenset({"finished", "stopped", "fault"})


class FloodError(RuntimeError):
    """Too little of the daemon's run is left for a flood and the status after it."""

RATE_LIMITED: Final = "rate limited"
# One flood cycle: a valid start, garbage bytes, a map with an unknown field, an unknown
# verb, a load of a non-map. A stop would end a ``qbotd sim`` run, so it is opt-in.
FLOOD_MIX: Final = (
    ("start", msgpack.packb({}, use_bin_type=True)),
    ("start", b"\xc1\xff garbage"),
    ("start", msgpack.packb({"speed": 9}, use_bin_type=True)),
    ("jump", b""),
    ("load", msgpack.packb([1, 2], use_bin_type=True)),
)


def session_to(*endpoints: str) -> zenoh.Session:
    """A peer session connecting to ``endpoints`` (loopback), listening nowhere."""
    config = {
        "mode": "peer",
        "listen": {"endpoints": []},
        "connect": {"endpoints": list(endpoints)},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    return zenoh.open(zenoh.Config.from_json5(json.dumps(config)))


@dataclass(frozen=True, slots=True)
class CommandFlood:
    """sent: queries sent; answered: replies received; rate_limited: replies saying so;
    refused_other: other refusals; accepted: ok replies; tick_rate_hz: the daemon's ticks
    a second over the flood (its state messages' seq over their stamps); overruns: its
    loop's overruns from its status before and after (None when no status came after: on
    a starved daemon the query waits behind the flood's); mode_after: its mode after (the
    last state's, without that status);
    seconds: the window flooded, requested_s: the one asked for (more, when the run had
    too little left, ``fitted_seconds``)."""

    rate_hz: float
    seconds: float
    sent: int
    answered: int
    rate_limited: int
    refused_other: int
    accepted: int
    tick_rate_hz: float
    overruns: int | None
    mode_after: str
    requested_s: float

    @property
    def refused(self) -> int:
        """Every refusal: rate limited or not."""
        return self.rate_limited + self.refused_other


class _Replies:
    def __init__(self) -> None:
        self.answered = self.rate_limited = self.refused = self.accepted = 0
        self._lock = threading.Lock()

    def __call__(self, reply: zenoh.Reply) -> None:
        if reply.ok is None:
            return
        answer = decode_reply(reply.ok.payload.to_bytes())
        with self._lock:
            self.answered += 1
            if answer.ok:
                self.accepted += 1
            elif answer.error == RATE_LIMITED:
                self.rate_limited += 1
            else:
                self.refused += 1


class _States:
    """The first and last state seen (seq, the daemon's stamp) and the last mode: the
    loop's own tick rate over the flood on its own clock, whatever the status queries
    wait behind. A zenoh thread writes; read after the subscriber is undeclared."""

    def __init__(self) -> None:
        self.first: tuple[int, float] | None = None
        self.last: tuple[int, float] | None = None
        self.mode: str | None = None

    def __call__(self, sample: zenoh.Sample) -> None:
        try:
            state = msgpack.unpackb(sample.payload.to_bytes())
            point, mode = (int(state["seq"]), float(state["stamp"])), str(state["mode"])
        except (ValueError, TypeError, KeyError, msgpack.UnpackException):
            return  # not the daemon's state message: not counted
        if self.first is None:
            self.first = point
        self.last, self.mode = point, mode

    def rate_hz(self) -> float | None:
        if self.first is None or self.last is None or self.last[1] <= self.first[1]:
            return None
        return (self.last[0] - self.first[0]) / (self.last[1] - self.first[1])


def status_of(session: zenoh.Session, robot_id: str, timeout_s: float = 5.0) -> dict[str, Any]:
    """The status map, asked again until ``timeout_s``: a get sent before the session knows
    the daemon's queryable (a busy machine) ends with no reply at all."""
    deadline = time.monotonic() + timeout_s
    while (left_s := deadline - time.monotonic()) > 0.0:
        for reply in session.get(RobotKeys(robot_id).status, timeout=max(0.1, left_s)):
            if reply.ok is not None:
                status: dict[str, Any] = msgpack.unpackb(reply.ok.payload.to_bytes())
                return status
        time.sleep(0.05)
    raise TimeoutError(f"no status from {robot_id} within {timeout_s:g} s")


def fitted_seconds(seconds: float, status: dict[str, Any], end_t_s: float | None) -> float:
    """The flood's window: ``seconds``, or less when the run (``status``, running) ends at
    trajectory time ``end_t_s`` sooner than the window and ``FLOOD_TAIL_S`` after it;
    FloodError when less than ``MIN_FLOOD_S`` would be left, or the run is over."""
    if end_t_s is None:
        return seconds
    mode = status.get("mode")
    if mode in _OVER:
        raise FloodError(f"the run is over (mode {mode}) before the flood could begin")
    if mode != "running":
        return seconds
    left_s = end_t_s - float(status["t"]) - FLOOD_TAIL_S
    if left_s < MIN_FLOOD_S:
        raise FloodError(
            f"the run ends {end_t_s - float(status['t']):.1f} s after the flood would begin:"
            f" too little for a flood and the status after it ({FLOOD_TAIL_S:g} s)"
        )
    return min(seconds, left_s)


def command_flood(
    endpoint: str,
    robot_id: str,
    rate_hz: float,
    seconds: float,
    *,
    mix: Sequence[tuple[str, bytes]] = FLOOD_MIX,
    end_t_s: float | None = None,
) -> CommandFlood:
    """Send ``rate_hz`` commands a second for ``seconds`` (cycling through ``mix``, as
    batches every 10 ms) and report the replies and the daemon's loop meanwhile. With
    ``end_t_s`` (the trajectory time the daemon's run ends at), the window is shortened
    to what the run has left (``fitted_seconds``)."""
    requested_s = seconds
    keys = RobotKeys(robot_id)
    session = session_to(endpoint)
    replies, states = _Replies(), _States()
    try:
        deadline_s = time.monotonic() + 10.0
        while not session.info.peers_zid() and time.monotonic() < deadline_s:
            time.sleep(0.02)
        try:
            before = status_of(session, robot_id)
        except TimeoutError as exc:
            raise TimeoutError(f"before the flood: {exc}") from None
        t0_s = time.monotonic()
        seconds = fitted_seconds(seconds, before, end_t_s)
        state_sub = session.declare_subscriber(keys.state, states)
        slot_s = 0.01
        per_slot = rate_hz * slot_s
        sent = 0
        slots = int(seconds / slot_s)
        for k in range(slots):
            remaining_s = t0_s + k * slot_s - time.monotonic()
            if remaining_s > 0.0:
                time.sleep(remaining_s)
            while sent < (k + 1) * per_slot:
                verb, payload = mix[sent % len(mix)]
                session.get(keys.cmd(verb), replies, payload=payload, timeout=2.0)
                sent += 1
        state_sub.undeclare()  # type: ignore[no-untyped-call]
        t1_s = time.monotonic()
        after: dict[str, Any] | None = None
        if session.info.peers_zid():  # else the daemon is gone (its process ended): no wait
            try:  # queued behind the flood's queries on a starved daemon: late, or never
                after = status_of(session, robot_id)
            except TimeoutError:
                pass
        time.sleep(0.5)  # the last replies
    finally:
        session.close()  # type: ignore[no-untyped-call]
    if after is not None:
        overruns: int | None = int(after["loop"]["overruns"]) - int(before["loop"]["overruns"])
        mode_after = str(after["mode"])
    else:
        overruns, mode_after = None, states.mode or "unknown"
    tick_rate_hz = states.rate_hz()
    if tick_rate_hz is None:  # no state telemetry: the status counters over the window
        if after is None:
            raise TimeoutError("no state during the flood and no status after it")
        tick_rate_hz = (int(after["seq"]) - int(before["seq"])) / (t1_s - t0_s)
    return CommandFlood(
        rate_hz, seconds, sent, replies.answered, replies.rate_limited, replies.refused,
        replies.accepted, tick_rate_hz, overruns, mode_after, requested_s,
    )  # fmt: skip
