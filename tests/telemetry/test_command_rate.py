"""Command admission: the token bucket, "rate limited" replies over real zenoh, stops exempt and
coalesced, and the [telemetry] keys command_rate_hz, command_burst and state_publish."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

import pytest

from gains import GainTable
from qbotd.config import ConfigError, parse_config
from qbotd.control.modes import Mode
from qbotd.control.table_source import open_table
from qbotd.runtime.daemon import Request
from qbotd.telemetry import QbotClient, Status, StopCommand, ZenohSettings
from qbotd.telemetry.commands import decode_reply
from qbotd.telemetry.glue import CommandBridge, start_telemetry
from qbotd.telemetry.ratelimit import TokenBucket
from tests.telemetry.live import LiveDaemon, free_port
from tests.telemetry.test_command_limits import Replies
from tests.telemetry.test_stale_commands import Ticker, make_daemon

ROBOT = "qbot"


@pytest.fixture(scope="module")
def table() -> GainTable:
    return open_table("builtin:circle_r0.5_T9")


def test_token_bucket_admits_the_burst_then_the_rate() -> None:
    now = [100.0]
    bucket = TokenBucket(8.0, 3, clock=lambda: now[0])
    assert [bucket.take() for _ in range(5)] == [True, True, True, False, False]
    now[0] += 0.125  # one token's worth (exact in binary)
    assert [bucket.take() for _ in range(2)] == [True, False]
    now[0] += 60.0  # refills to the burst, never beyond
    assert sum(bucket.take() for _ in range(10)) == 3
    assert bucket.refused == 2 + 1 + 7


def test_token_bucket_is_exact_across_threads() -> None:
    bucket = TokenBucket(1e-9, 500)  # no refill to speak of: exactly the burst gets through
    admitted: list[int] = []

    def hammer() -> None:
        admitted.append(sum(bucket.take() for _ in range(300)))

    threads = [threading.Thread(target=hammer) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(10.0)
    assert sum(admitted) == 500 and bucket.refused == 700


@pytest.fixture
def limited(fresh_daemon: Callable[..., LiveDaemon]) -> Iterator[tuple[LiveDaemon, QbotClient]]:
    """A daemon whose bucket never refills within the test: the counts are exact."""
    live = fresh_daemon(telemetry__command_rate_hz=1e-6, telemetry__command_burst=5)
    with live.client() as c:
        yield live, c


def test_the_excess_is_refused_rate_limited_and_counted(
    limited: tuple[LiveDaemon, QbotClient],
) -> None:
    live, client = limited
    replies = []
    for i in range(20):  # garbage, unknown verbs and valid loads alike draw tokens
        verb, payload = [("load", b"\xc1"), ("jump", b""), ("load", b"\x81\xa5table\xa1t")][i % 3]
        replies.append(decode_reply(client.command_raw(ROBOT, verb, payload)))
    limited_replies = [r for r in replies if r.error == "rate limited"]
    assert len(limited_replies) == 15 and not any(r.ok for r in limited_replies)
    assert all(r.error != "rate limited" for r in replies[:5])
    assert replies[2].error is not None and replies[2].error.startswith("refused: cannot read")
    for _ in range(10):  # stops are never rate limited
        assert client.command(ROBOT, "stop").ok
    counters = client.status(ROBOT)["telemetry"]
    assert counters["commands_rate_limited"] == 15
    assert counters["commands_received"] == 30 and counters["commands_handled"] == 10 + 1
    assert counters["commands_rejected"] == 4  # the garbage and unknown verbs among the first 5
    assert live.mode == "idle" and live.daemon.runs == 0


def test_a_flood_of_stops_is_one_request_per_tick_and_every_stop_is_answered(
    table: GainTable,
) -> None:
    daemon, plant, clock, _ = make_daemon(table)
    bridge = CommandBridge(daemon, daemon.config)
    try:
        replies = Replies()
        for _ in range(200):  # nobody ticks yet
            bridge.accept(StopCommand(), replies)
        deadline = time.monotonic() + 2.0
        while daemon._requests._slots.qsize() < 1 and time.monotonic() < deadline:  # noqa: SLF001
            time.sleep(0.001)
        assert daemon._requests._slots.qsize() == 1  # noqa: SLF001  # one request, not 200
        assert bridge.stops_coalesced >= 198
        with Ticker(daemon, plant, clock, period_s=0.01):
            got = replies.wait(200, timeout_s=5.0)
        assert len(got) == 200 and all(r.ok for r in got), {r.error for r in got}
    finally:
        bridge.close()


def test_a_stop_after_the_pending_one_was_taken_is_applied_on_its_own(table: GainTable) -> None:
    daemon, plant, clock, _ = make_daemon(table, telemetry__stop_holdoff_s=0.0)
    bridge = CommandBridge(daemon, daemon.config)
    try:
        with Ticker(daemon, plant, clock, period_s=0.01):
            assert daemon.submit(Request("start")) is None
            first = Replies()
            bridge.accept(StopCommand(), first)
            assert first.wait(1)[0].ok and daemon.mode is Mode.STOPPED
            assert daemon.submit(Request("start")) is None
            second = Replies()
            bridge.accept(StopCommand(), second)  # a new request: the first was answered
            assert second.wait(1)[0].ok and daemon.mode is Mode.STOPPED
    finally:
        bridge.close()


@pytest.mark.parametrize(
    ("telemetry", "key"),
    [
        ({"command_rate_hz": 0.0}, "telemetry.command_rate_hz"),
        ({"command_rate_hz": float("nan")}, "telemetry.command_rate_hz"),
        ({"command_rate_hz": 5000.0}, "telemetry.command_rate_hz"),
        ({"command_burst": 0}, "telemetry.command_burst"),
        ({"command_burst": 5000}, "telemetry.command_burst"),
        ({"state_publish": "zenoh"}, "telemetry.state_publish"),
    ],
)
def test_the_new_keys_are_checked(telemetry: dict[str, object], key: str) -> None:
    with pytest.raises(ConfigError, match=key):
        parse_config({"telemetry": telemetry})


@pytest.mark.parametrize("mode", ["loop", "thread"])
def test_config_keys_reach_the_daemons_telemetry(table: GainTable, mode: str) -> None:
    """Through start_telemetry, as the service does: the bucket's limits and the publisher
    (a qbotd-telemetry thread only with "thread")."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    config = parse_config({"telemetry": {"listen": [endpoint], "command_rate_hz": 1e-3,
                                         "command_burst": 3, "state_publish": mode}})  # fmt: skip
    daemon, *_ = make_daemon(table)
    daemon.config = config
    telemetry, bridge = start_telemetry(config, daemon, lambda: Status(mode="idle"))
    try:
        names = {t.name for t in threading.enumerate()}
        assert ("qbotd-telemetry" in names) is (mode == "thread"), names
        with QbotClient(settings=ZenohSettings(connect=(endpoint,)), timeout_s=3.0) as client:
            replies = [client.command(ROBOT, "jump") for _ in range(8)]
            assert [r.error == "rate limited" for r in replies] == [False] * 3 + [True] * 5
            assert client.command(ROBOT, "stop").error != "rate limited"  # nobody ticks here
        assert telemetry.counters().commands_rate_limited == 5
    finally:
        bridge.close()
        telemetry.close()
