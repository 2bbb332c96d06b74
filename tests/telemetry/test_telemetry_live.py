"""Telemetry over real zenoh sessions on loopback: rate, schema, slow subscribers, liveliness."""

from __future__ import annotations

import time

import msgpack
import pytest
from conftest import Daemon

from qbotd.runtime.records import Event
from qbotd.telemetry import QbotClient, Telemetry, ZenohSettings
from qbotd.telemetry.demo import make_tick
from tests.telemetry.test_telemetry_schema import STATE_FIELDS


def wait_for(predicate: object, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():  # type: ignore[operator]
            return True
        time.sleep(0.01)
    return False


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


@pytest.mark.timing
def test_subscriber_gets_every_tick_at_the_publish_rate(daemon: Daemon, client: QbotClient) -> None:
    received: list[tuple[float, dict[str, object]]] = []
    sub = client.subscribe(
        daemon.telemetry.keys.state,
        lambda payload: received.append((time.monotonic(), msgpack.unpackb(payload))),
    )
    time.sleep(0.5)  # let the subscription reach the daemon
    rate_hz, count = 100.0, 300
    t_start = time.monotonic()
    run_ticks(daemon.telemetry, count=count, rate_hz=rate_hz)
    publish_rate = (count - 1) / (time.monotonic() - t_start)
    assert wait_for(lambda: len(received) >= count, 5.0), f"got {len(received)} of {count}"
    sub.undeclare()
    seqs = [msg["seq"] for _, msg in received]
    assert seqs == list(range(count))
    assert all(set(msg) == STATE_FIELDS for _, msg in received)
    first, last = received[0][0], received[-1][0]
    rx_rate = (count - 1) / (last - first)
    assert abs(rx_rate - publish_rate) / publish_rate < 0.02, (rx_rate, publish_rate)
    assert abs(publish_rate - rate_hz) / rate_hz < 0.05
    counters = daemon.telemetry.counters()
    assert counters.published_ticks == count and counters.dropped_ticks == 0


@pytest.mark.timing
@pytest.mark.parametrize("mode", ["loop", "thread"])
def test_slow_subscriber_never_blocks_publish_tick(port: int, mode: str) -> None:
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


def test_events_status_and_liveliness(daemon: Daemon, client: QbotClient) -> None:
    events: list[dict[str, object]] = []
    sub = client.subscribe(daemon.telemetry.keys.event, lambda p: events.append(msgpack.unpackb(p)))
    time.sleep(0.5)
    daemon.telemetry.publish_event(Event(kind="mode", stamp_s=1.0, detail="idle -> ready", t_s=0.0))
    assert wait_for(lambda: events)
    sub.undeclare()
    assert events[0] == {"kind": "mode", "stamp": 1.0, "detail": "idle -> ready", "t": 0.0}
    status = client.status("qbot")
    assert status["mode"] == "idle" and status["drivers"]["base"] == "ok (toy)"
    assert status["telemetry"]["published_events"] == 1
    assert client.alive() == ["qbot"]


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
        sub.undeclare()
        assert "DELETE" in changes[0]


def test_commands_over_zenoh(daemon: Daemon, client: QbotClient, tmp_path: object) -> None:
    from pathlib import Path

    table = Path(str(tmp_path)) / "circle.npz"
    table.write_bytes(b"toy")
    assert client.command("qbot", "start").error == "no gain table loaded"
    assert client.command("qbot", "load", {"table": str(table)}).ok
    reply = client.command("qbot", "start", {"x0": [0.4, 0.0, 1.57]})
    assert reply.ok and reply.mode == "running" and daemon.robot.mode == "running"
    assert client.command("qbot", "start").error == "already running"
    assert client.command("qbot", "stop").mode == "stopped"
    bad = client.command("qbot", "fly")
    assert not bad.ok and bad.error is not None and "unknown verb" in bad.error


@pytest.mark.parametrize("robot", ["nobody"])
def test_no_daemon_is_a_clear_error(daemon: Daemon, client: QbotClient, robot: str) -> None:
    from qbotd.telemetry import NoReplyError

    client.timeout_s = 0.5
    with pytest.raises(NoReplyError, match="no daemon with robot id .nobody. answers"):
        client.command(robot, "stop")
    assert daemon.robot.commands == []
