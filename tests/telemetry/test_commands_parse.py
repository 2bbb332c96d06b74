"""Command payload validation and the dispatcher, without a network."""

from __future__ import annotations

import math

import msgpack
import pytest

from qbotd.telemetry import (
    Command,
    CommandError,
    CommandReply,
    LoadCommand,
    RobotKeys,
    StartCommand,
    StopCommand,
    parse_command,
)
from qbotd.telemetry.commands import decode_reply
from qbotd.telemetry.dispatch import CommandDispatcher


def pack(obj: object) -> bytes:
    data: bytes = msgpack.packb(obj, use_bin_type=True)
    return data


@pytest.mark.parametrize(
    ("verb", "payload", "expected"),
    [
        ("start", b"", StartCommand()),
        ("start", pack({}), StartCommand()),
        ("start", pack({"table": "/t.npz"}), StartCommand(table="/t.npz")),
        ("start", pack({"x0": [0.4, 0, 1.5], "check_x0": False}),
         StartCommand(x0=(0.4, 0.0, 1.5), check_x0=False)),
        ("stop", b"", StopCommand()),
        ("load", pack({"table": "gains/c.npz"}), LoadCommand(table="gains/c.npz")),
    ],
    ids=["start-empty", "start-map", "start-table", "start-x0", "stop", "load"],
)  # fmt: skip
def test_valid(verb: str, payload: bytes, expected: object) -> None:
    assert parse_command(verb, payload) == expected


@pytest.mark.parametrize(
    ("verb", "payload", "message"),
    [
        ("jump", b"", "unknown verb 'jump'"),
        ("start", b"\xc1\xff", "not valid msgpack"),
        ("start", pack({"table": "a"})[:-1], "not valid msgpack"),
        ("start", pack({}) + b"\x00", "not valid msgpack"),
        ("start", pack([1, 2]), "must be a msgpack map, got list"),
        ("start", pack(3), "must be a msgpack map, got int"),
        ("start", pack({1: 2}), "field names must be strings"),
        ("start", pack({"speed": 9.0}), "unknown field(s) for 'start': 'speed'"),
        ("stop", pack({"now": True}), "unknown field(s) for 'stop'"),
        ("load", b"", "missing field 'table'"),
        ("load", pack({"table": 5}), "field 'table' must be a string path, got int"),
        ("load", pack({"table": ""}), "non-empty path"),
        ("load", pack({"table": "a\x00b"}), "non-empty path"),
        ("start", pack({"check_x0": 1}), "field 'check_x0' must be a bool, got int"),
        ("start", pack({"x0": [0, 0]}), "field 'x0' must be a list"),
        ("start", pack({"x0": [0, 0, "a"]}), "must hold numbers, got str"),
        ("start", pack({"x0": [0, 0, True]}), "must hold numbers, got bool"),
        ("start", pack({"x0": [0, math.nan, 0]}), "finite"),
        ("start", pack({"x0": [math.inf, 0, 0]}), "finite"),
        ("start", b"\x91" * 5000, "exceeds"),
    ],
)
def test_invalid_names_the_problem(verb: str, payload: bytes, message: str) -> None:
    with pytest.raises(CommandError) as info:
        parse_command(verb, payload)
    assert message in str(info.value)


class Seen:
    """A handler that keeps what reaches it (the dispatcher alone is under test)."""

    def __init__(self) -> None:
        self.commands: list[Command] = []

    def handle(self, command: Command) -> CommandReply:
        self.commands.append(command)
        return CommandReply(ok=True, mode="idle")


def test_dispatcher_rejects_before_the_handler() -> None:
    seen = Seen()
    dispatcher = CommandDispatcher(RobotKeys(), seen)
    for key, payload in [
        ("qbot/qbot/cmd/start", b"\xc1"),
        ("qbot/qbot/cmd/**", b""),
        ("qbot/qbot/cmd/a/b", b""),
        ("qbot/other/cmd/start", b""),
    ]:
        reply = decode_reply(dispatcher.dispatch(key, payload))
        assert not reply.ok and reply.error
    assert seen.commands == []
    assert dispatcher.counters().rejected == 4
    assert decode_reply(dispatcher.dispatch("qbot/qbot/cmd/stop", b"")).ok
    assert seen.commands == [StopCommand()]


def test_handler_failure_is_an_error_reply() -> None:
    class Broken:
        def handle(self, command: object) -> CommandReply:
            raise RuntimeError("boom")

    dispatcher = CommandDispatcher(RobotKeys(), Broken())
    reply = decode_reply(dispatcher.dispatch("qbot/qbot/cmd/stop", b""))
    assert not reply.ok and reply.error is not None and "boom" in reply.error
