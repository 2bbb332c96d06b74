"""Fixtures: a toy daemon on a real zenoh session (loopback, free port) and a client session."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from qbotd.telemetry import QbotClient, Telemetry, ZenohSettings
from qbotd.telemetry.demo import ToyRobot


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


@pytest.fixture
def port() -> int:
    return free_port()


@dataclass
class Daemon:
    telemetry: Telemetry
    robot: ToyRobot
    endpoint: str


@pytest.fixture
def daemon() -> Iterator[Daemon]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    robot = ToyRobot()
    telemetry = Telemetry(
        settings=ZenohSettings(listen=(endpoint,)),
        status_provider=robot.status,
        command_handler=robot,
        # These tests are about validation and replies, not admission (test_command_rate's).
        command_rate_hz=1e9,
        command_burst=10**9,
    )
    telemetry.start()
    try:
        yield Daemon(telemetry, robot, endpoint)
    finally:
        telemetry.close()


@pytest.fixture
def client(daemon: Daemon) -> Iterator[QbotClient]:
    with QbotClient(settings=ZenohSettings(connect=(daemon.endpoint,)), timeout_s=3.0) as c:
        yield c
