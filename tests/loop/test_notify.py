"""systemd notify over a real AF_UNIX datagram socket (path and abstract), env via monkeypatch."""

from __future__ import annotations

import logging
import os
import random
import socket
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from qbotd.runtime.notify import Notifier


@pytest.fixture
def path_socket(tmp_path: Path) -> Iterator[tuple[socket.socket, str]]:
    path = str(tmp_path / "notify.sock")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    sock.settimeout(5.0)
    yield sock, path
    sock.close()


@pytest.fixture
def abstract_socket() -> Iterator[tuple[socket.socket, str]]:
    name = f"qbotd-test-{uuid.uuid4().hex}"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind("\0" + name)
    sock.settimeout(5.0)
    yield sock, "@" + name
    sock.close()


def receive(sock: socket.socket, n: int) -> list[str]:
    return [sock.recv(4096).decode() for _ in range(n)]


@pytest.mark.parametrize("kind", ["path_socket", "abstract_socket"])
def test_ready_watchdog_stopping_arrive_in_order(
    kind: str, request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch
) -> None:
    sock, value = request.getfixturevalue(kind)
    monkeypatch.setenv("NOTIFY_SOCKET", value)
    monkeypatch.setenv("WATCHDOG_USEC", "2000000")
    monkeypatch.setenv("WATCHDOG_PID", str(os.getpid()))
    notifier = Notifier.from_env()
    assert notifier.enabled and notifier.watchdog_interval_s() == pytest.approx(1.0)
    assert notifier.ready("mode idle, 100 Hz")
    assert notifier.watchdog()
    assert notifier.status("mode running\nlap 1")
    assert notifier.stopping()
    notifier.close()
    assert receive(sock, 4) == [
        "READY=1\nSTATUS=mode idle, 100 Hz",
        "WATCHDOG=1",
        "STATUS=mode running lap 1",
        "STOPPING=1",
    ]
    assert notifier.sent == 4 and notifier.errors == 0


def test_kick_rate_limits_watchdog_pings(
    path_socket: tuple[socket.socket, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    sock, value = path_socket
    monkeypatch.setenv("NOTIFY_SOCKET", value)
    monkeypatch.setenv("WATCHDOG_USEC", "200000")  # 0.2 s -> ping every 0.1 s
    monkeypatch.delenv("WATCHDOG_PID", raising=False)
    notifier = Notifier.from_env()
    sent = [notifier.kick(k * 0.01) for k in range(100)]  # 1 s of 100 Hz ticks
    assert sum(sent) == 10 and sent[0] and sent[10] and not sent[9]
    assert receive(sock, 10) == ["WATCHDOG=1"] * 10
    notifier.close()


def test_unset_socket_is_a_silent_no_op(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NOTIFY_SOCKET", raising=False)
    monkeypatch.delenv("WATCHDOG_USEC", raising=False)
    notifier = Notifier.from_env()
    assert not notifier.enabled
    assert not notifier.ready() and not notifier.watchdog() and not notifier.stopping()
    assert not notifier.kick(100.0)
    assert notifier.watchdog_interval_s() is None and notifier.errors == 0


def test_watchdog_for_another_pid_is_ignored(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WATCHDOG_USEC", "2000000")
    monkeypatch.setenv("WATCHDOG_PID", str(os.getpid() + 1))
    assert Notifier.from_env().watchdog_timeout_s() is None


@pytest.mark.parametrize("usec", ["abc", "-5", "0", "1e6", ""])
def test_malformed_watchdog_usec_means_no_watchdog(usec: str) -> None:
    assert Notifier.from_env({"WATCHDOG_USEC": usec}).watchdog_timeout_s() is None


def test_missing_socket_counts_errors_and_logs_once(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    notifier = Notifier.from_env({"NOTIFY_SOCKET": str(tmp_path / "nobody-listens")})
    with caplog.at_level(logging.WARNING, logger="qbotd.runtime.notify"):
        results = [notifier.watchdog() for _ in range(50)]
    assert not any(results) and notifier.errors == 50
    assert len([r for r in caplog.records if r.levelno == logging.WARNING]) == 1
    notifier.close()


def test_full_receiver_does_not_block(path_socket: tuple[socket.socket, str]) -> None:
    sock, value = path_socket
    notifier = Notifier.from_env({"NOTIFY_SOCKET": value})
    # Nobody reads: the receive queue fills and sends fail (EAGAIN) instead of blocking.
    results = [notifier.status("x" * 150) for _ in range(5000)]
    assert results[0] and not all(results)
    assert notifier.errors == results.count(False)
    notifier.close()


def test_random_notify_socket_values_never_raise() -> None:
    rng = random.Random(5)
    alphabet = "/@abc\0\n=é. "
    for _ in range(300):
        value = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 30)))
        notifier = Notifier.from_env({"NOTIFY_SOCKET": value, "WATCHDOG_USEC": value})
        notifier.ready()
        notifier.kick(1.0)
        notifier.stopping(value)
        notifier.close()
