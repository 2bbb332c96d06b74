"""The command limits of [telemetry] each have an effect, and endpoints are checked with the
key's name (no network here beyond none at all: the daemon is not ticked)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from gains import GainTable
from qbotd.config import Config, ConfigError, parse_config
from qbotd.control.modes import Mode
from qbotd.control.table_load import TableLoader, TableLoadError
from qbotd.control.table_source import open_table
from qbotd.runtime.command_queue import TIMED_OUT
from qbotd.runtime.daemon import Daemon
from qbotd.telemetry import CommandReply, StartCommand, StopCommand, TelemetryConfigError
from qbotd.telemetry.endpoints import check_endpoint
from qbotd.telemetry.glue import CommandBridge
from tests.telemetry.test_stale_commands import Ticker, make_daemon


@pytest.fixture(scope="module")
def table() -> GainTable:
    return open_table("builtin:circle_r0.5_T9")


class Replies:
    def __init__(self) -> None:
        self.got: list[CommandReply] = []
        self._lock = threading.Lock()

    def __call__(self, reply: CommandReply) -> None:
        with self._lock:
            self.got.append(reply)

    def wait(self, count: int, timeout_s: float = 5.0) -> list[CommandReply]:
        deadline = time.monotonic() + timeout_s
        while len(self.got) < count and time.monotonic() < deadline:
            time.sleep(0.002)
        return list(self.got)


@pytest.fixture
def bridge_on(table: GainTable) -> Iterator[object]:
    made: list[CommandBridge] = []

    def make(**config: object) -> tuple[Daemon, CommandBridge, Ticker]:
        daemon, plant, clock, _ = make_daemon(table, **config)
        bridge = CommandBridge(daemon, daemon.config)
        made.append(bridge)
        return daemon, bridge, Ticker(daemon, plant, clock, period_s=0.01)

    yield make
    for bridge in made:
        bridge.close()


@pytest.mark.parametrize("queue", [1, 4])
def test_command_queue_bounds_the_waiting_commands(bridge_on: object, queue: int) -> None:
    daemon, bridge, _ = bridge_on(telemetry__command_queue=queue)  # type: ignore[operator]
    replies = Replies()
    for _ in range(queue + 10):  # nobody ticks: `queue` wait (and one more, if the worker
        bridge.accept(StartCommand(), replies)  # took the first already)
    busy = [r for r in replies.wait(9, timeout_s=1.0) if r.error and r.error.startswith("busy")]
    assert len(busy) in (9, 10), [r.error for r in replies.got]
    assert f"busy: {queue} commands" in (busy[0].error or "")
    rest = replies.wait(queue + 10, timeout_s=5.0)[len(busy) :]  # the others time out
    assert {r.error for r in rest} == {TIMED_OUT} and daemon.mode is Mode.IDLE


@pytest.mark.parametrize("holdoff_s", [0.0, 30.0])
def test_stop_holdoff_refuses_starts_right_after_a_stop(
    bridge_on: object, holdoff_s: float
) -> None:
    daemon, bridge, ticker = bridge_on(telemetry__stop_holdoff_s=holdoff_s)  # type: ignore[operator]
    with ticker:
        stopped, started = Replies(), Replies()
        bridge.accept(StopCommand(), stopped)
        assert stopped.wait(1)[0].ok
        bridge.accept(StartCommand(), started)
        reply = started.wait(1)[0]
    if holdoff_s:
        assert not reply.ok and "stop_holdoff_s" in (reply.error or ""), reply
        assert daemon.mode is Mode.IDLE
    else:
        assert reply.ok, reply


def test_a_fifo_or_directory_is_refused_before_it_is_opened(tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "t.npz"
    os.mkfifo(fifo)
    loader = TableLoader(tmp_path)
    began = time.monotonic()
    with pytest.raises(TableLoadError, match="is a FIFO, not a regular file"):
        loader.load("t.npz", timeout_s=5.0)
    with pytest.raises(TableLoadError, match="is a directory"):
        loader.load(str(tmp_path), timeout_s=5.0)
    with pytest.raises(TableLoadError, match="cannot read the table"):
        loader.load("absent.npz", timeout_s=5.0)
    assert time.monotonic() - began < 1.0  # nothing waited on the FIFO's writer


@pytest.mark.parametrize(
    ("endpoint", "listen", "message"),
    [
        ("foo/bar", True, "is not a zenoh endpoint"),
        ("tcp/127.0.0.1", True, "must be tcp/HOST:PORT"),
        ("tcp/127.0.0.1:99999", True, "port '99999'"),
        ("tcp/127.0.0.1:0", False, "a port is 1 to 65535"),
        ("udp/:7447", True, "must be udp/HOST:PORT"),
        ("unixsock-stream/", True, "names no socket path"),
    ],
)
def test_bad_endpoints_name_the_key(endpoint: str, listen: bool, message: str) -> None:
    with pytest.raises(TelemetryConfigError, match=message) as caught:
        check_endpoint(endpoint, "telemetry.listen", listen=listen)
    assert str(caught.value).startswith("telemetry.listen: ")


@pytest.mark.parametrize(
    "endpoint",
    [
        "tcp/127.0.0.1:7447",
        "tcp/[::1]:7447",
        "tcp/robot-3.lab:7447",
        "tcp/0.0.0.0:0",
        "udp/127.0.0.1:7447",
        "unixsock-stream//run/qbotd.sock",
    ],  # fmt: skip
)
def test_good_endpoints_pass(endpoint: str) -> None:
    assert check_endpoint(endpoint, "k", listen=True) == endpoint


@pytest.mark.parametrize(
    ("telemetry", "message"),
    [
        ({"listen": ["foo/bar"]}, "telemetry.listen: 'foo/bar' is not a zenoh endpoint"),
        ({"connect": ["tcp/127.0.0.1:0"]}, "telemetry.connect: 'tcp/127.0.0.1:0' has port"),
        ({"command_timeout_s": 0.0}, "telemetry.command_timeout_s"),
        ({"command_queue": 0}, "telemetry.command_queue"),
        ({"stop_holdoff_s": -1.0}, "telemetry.stop_holdoff_s"),
        ({"id_check_s": 0.0}, "telemetry.id_check_s"),
    ],
)
def test_telemetry_config_errors_name_the_key(telemetry: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_config({"telemetry": telemetry})
    assert Config().telemetry.listen == ()  # the default leaves listen to zenoh_config
