"""Telemetry over real zenoh sessions on loopback: rate, schema, slow subscribers, liveliness.

The daemon's own stream comes from the real daemon on the plant (``tests.telemetry.live``);
the publisher's limits (a slow subscriber, a full queue) are tested on Telemetry alone with
synthetic ticks. The module's daemon comes up at the first test that uses it: those
tests come last, so the publisher's timing tests do not share the process with its loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgpack
import pytest

from qbotd.config.words import StatePublish
from qbotd.telemetry import NoReplyError, QbotClient, RobotKeys, Telemetry, ZenohSettings
from tests.telemetry.live import TABLE, LiveDaemon
from tests.telemetry.test_telemetry_schema import STATE_FIELDS
from tests.telemetry.ticks import make_tick

STATE = RobotKeys("qbot").state
EVENT = RobotKeys("qbot").event


def wait_for(predicate: Callable[[], object], timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return False


def counters(client: QbotClient) -> dict[str, int]:
    """The daemon's telemetry counters, from its status."""
    found: dict[str, int] = client.status("qbot")["telemetry"]
    return found


def run_ticks(telemetry: Telemetry, *, count: int, rate_hz: float) -> list[float]:
    """Publish ``count`` ticks on absolute deadlines; return each publish_tick call's duration."""
    period_s, durations = 1.0 / rate_hz, []
    t0 = time.monotonic()
    for seq in range(count):
        rec = make_tick(seq, dt_s=period_s)
        start = time.perf_counter()
        telemetry.publish_tick(rec)
        durations.append(time.perf_counter() - start)
        time.sleep(max(0.0, t0 + (seq + 1) * period_s - time.monotonic()))
    return durations


@pytest.mark.alone
@pytest.mark.timing
@pytest.mark.parametrize("mode", ["loop", "thread"])
def test_slow_subscriber_never_blocks_publish_tick(port: int, mode: StatePublish) -> None:
    endpoint = f"tcp/127.0.0.1:{port}"
    telemetry = Telemetry(settings=ZenohSettings(listen=(endpoint,)), state_publish=mode)
    seen: list[int] = []

    def slow(payload: bytes) -> None:
        seen.append(msgpack.unpackb(payload)["seq"])
        time.sleep(0.05)

    with telemetry, QbotClient(settings=ZenohSettings(connect=(endpoint,))) as client:
        sub = client.subscribe(telemetry.keys.state, slow)
        time.sleep(0.5)
        durations = run_ticks(telemetry, count=400, rate_hz=200.0)
        wait_for(lambda: telemetry.counters().published_ticks >= 400, 2.0)
        counters = telemetry.counters()
        sub.undeclare()
    durations.sort()
    p99, worst = durations[int(0.99 * len(durations))], durations[-1]
    # Generous: a put with DROP is an enqueue into zenoh's pipeline, 20 to 200 us measured
    # on the loop thread of a shared 2-core machine (a deque append: microseconds); a
    # blocked put would take the subscriber's 50 ms for every tick.
    assert p99 < 0.005 and worst < 0.03, (p99, worst)
    print(f"{mode}: publish_tick p99 {p99 * 1e6:.1f} us, worst {worst * 1e6:.1f} us, {counters}")
    # zenoh drops for the slow subscriber, on the publishing side nothing is held up.
    assert counters.published_ticks + counters.dropped_ticks == 400
    assert counters.published_ticks >= 390
    assert len(seen) < 400  # the subscriber really was too slow to see everything


def test_full_queue_drops_oldest_and_counts(port: int) -> None:
    telemetry = Telemetry(
        settings=ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",)), tick_queue=8, state_publish="thread"
    )
    telemetry.start()
    try:
        total = 20_000
        start = time.perf_counter()
        for seq in range(total):
            telemetry.publish_tick(make_tick(seq))
        per_call = (time.perf_counter() - start) / total
    finally:
        telemetry.close()
    counters = telemetry.counters()
    assert counters.published_ticks + counters.dropped_ticks == total
    assert per_call < 1e-4


def test_liveliness_token_goes_with_close(port: int) -> None:
    endpoint = f"tcp/127.0.0.1:{port}"
    telemetry = Telemetry(settings=ZenohSettings(listen=(endpoint,)), robot_id="r7")
    telemetry.start()
    with QbotClient(settings=ZenohSettings(connect=(endpoint,)), timeout_s=1.0) as c:
        assert c.alive() == ["r7"]
        changes: list[str] = []
        sub = c._session.liveliness().declare_subscriber(
            "qbot/*/alive", lambda s: changes.append(str(s.kind))
        )
        telemetry.close()
        assert wait_for(lambda: changes, 5.0)
        sub.undeclare()  # type: ignore[no-untyped-call]
        assert "DELETE" in changes[0]


@pytest.mark.alone
@pytest.mark.timing
def test_subscriber_gets_every_tick_at_the_loop_rate(
    daemon: LiveDaemon, client: QbotClient
) -> None:
    """The daemon's own ticks: every one, in order, received as fast as its loop ticks them."""
    received: list[tuple[float, dict[str, Any]]] = []
    sub = client.subscribe(
        STATE, lambda payload: received.append((time.monotonic(), msgpack.unpackb(payload)))
    )
    assert wait_for(lambda: received, 3.0), "the subscription never reached the daemon"
    time.sleep(0.5)  # settle: right after the first sample, 8 ticks were once seen missing
    dropped = counters(client)["dropped_ticks"]
    first, count = len(received), 200
    assert wait_for(lambda: len(received) >= first + count, 5.0), f"got {len(received) - first}"
    sub.undeclare()
    window = received[first : first + count]
    seqs = [msg["seq"] for _, msg in window]
    gaps = [(a, b) for a, b in zip(seqs, seqs[1:], strict=False) if b != a + 1]
    dropped_now = counters(client)["dropped_ticks"] - dropped  # by the daemon's queue
    assert not gaps, f"missing after (seq, next seq) {gaps[:5]}; queue dropped {dropped_now}"
    assert all(set(msg) == STATE_FIELDS for _, msg in window)
    tick_rate = (count - 1) / (window[-1][1]["stamp"] - window[0][1]["stamp"])
    rx_rate = (count - 1) / (window[-1][0] - window[0][0])
    assert abs(rx_rate - tick_rate) / tick_rate < 0.02, (rx_rate, tick_rate)
    # the loop's own rate is the loop's tests' (a loaded machine skips late deadlines)
    assert 0.5 * daemon.config.daemon.rate_hz < tick_rate < 1.05 * daemon.config.daemon.rate_hz
    assert dropped_now == 0


def test_events_status_and_liveliness(daemon: LiveDaemon, client: QbotClient) -> None:
    """A run's mode changes reach an event subscriber; status says what the daemon runs."""
    events: list[dict[str, Any]] = []
    sub = client.subscribe(EVENT, lambda p: events.append(msgpack.unpackb(p)))
    time.sleep(0.3)  # let the subscription reach the daemon
    published = counters(client)["published_events"]
    assert client.command("qbot", "start").ok
    daemon.wait_mode("running")
    assert client.command("qbot", "stop").mode == "stopped"
    assert wait_for(lambda: len(events) >= 3)
    sub.undeclare()
    assert [e["kind"] for e in events] == ["starting", "running", "stopped"], events
    assert all(set(e) == {"kind", "stamp", "detail", "t"} for e in events)
    assert events[0]["detail"].endswith(f"on {TABLE}")
    assert events[2]["detail"] == "stopped by command"
    assert events[0]["stamp"] < events[1]["stamp"] <= events[2]["stamp"]
    status = client.status("qbot")
    assert status["mode"] == "stopped" and status["table"] == TABLE
    assert status["drivers"]["base"].startswith("plant: ok"), status["drivers"]
    assert status["telemetry"]["published_events"] == published + 3
    assert client.alive() == ["qbot"]


def test_commands_over_zenoh(daemon: LiveDaemon, client: QbotClient, tmp_path: Path) -> None:
    """The daemon's own answers: loads and starts refused with the reason, a run through
    starting to running, a start and a load refused while it runs, a stop that sticks."""
    missing = client.command("qbot", "load", {"table": str(tmp_path / "missing.npz")})
    assert missing.error is not None and missing.error.startswith("refused: cannot read the table")
    not_a_table = tmp_path / "circle.npz"
    not_a_table.write_bytes(b"toy")
    junk = client.command("qbot", "load", {"table": str(not_a_table)})
    assert not junk.ok and junk.error is not None and junk.error.startswith("refused: ")
    assert client.command("qbot", "load", {"table": TABLE}).ok
    far = client.command("qbot", "start", {"x0": [2.0, 2.0, 0.0]})
    assert far.error is not None and "from the expected x0" in far.error, far
    assert daemon.mode in ("idle", "stopped")  # nothing above moved the robot
    reply = client.command("qbot", "start")
    assert reply.ok and reply.mode in ("starting", "running"), reply
    daemon.wait_mode("running")
    assert client.command("qbot", "start").error == "already running"
    busy = client.command("qbot", "load", {"table": TABLE})
    assert busy.error == "cannot load a table while running; stop first"
    assert client.command("qbot", "stop").mode == "stopped"
    time.sleep(0.05)  # a few ticks: the stop sticks
    assert daemon.mode == "stopped"
    bad = client.command("qbot", "fly")
    assert not bad.ok and bad.error is not None and "unknown verb" in bad.error


@pytest.mark.parametrize("robot", ["nobody"])
def test_no_daemon_is_a_clear_error(daemon: LiveDaemon, client: QbotClient, robot: str) -> None:
    received = counters(client)["commands_received"]
    client.timeout_s = 0.5
    with pytest.raises(NoReplyError, match="no daemon with robot id .nobody. answers"):
        client.command(robot, "stop")
    assert counters(client)["commands_received"] == received
