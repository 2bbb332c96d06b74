"""The lab configs of deploy/zenoh: viewers and strangers cannot command, operators can."""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import msgpack
import pytest
import zenoh
from conftest import free_port

from qbotd.telemetry import QbotClient, Telemetry, ZenohSettings
from qbotd.telemetry.config import make_zenoh_config
from qbotd.telemetry.demo import ToyRobot, make_tick
from qbotd.telemetry.errors import AccessDeniedError, AuthenticationError

DEPLOY = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"
CREDENTIALS = DEPLOY / "credentials.example.txt"


def installed(name: str, tmp_path: Path) -> Path:
    """A copy of a shipped config whose credentials file is the example one."""
    text = (DEPLOY / name).read_text()
    assert "/etc/qbotd/zenoh-credentials.txt" in text or "usrpwd: { user" in text
    path = tmp_path / name
    path.write_text(text.replace("/etc/qbotd/zenoh-credentials.txt", str(CREDENTIALS)))
    return path


def client_as(who: str | None, endpoint: str) -> QbotClient:
    """A client with the shipped viewer/operator config, or with no credentials (None)."""
    path = None if who is None else DEPLOY / f"{who}.json5"
    return QbotClient(settings=ZenohSettings(connect=(endpoint,), config_path=path), timeout_s=1.0)


def raw_command_replies(c: QbotClient, key: str) -> int:
    """Query a command key directly (no matching check) and count replies of any kind."""
    payload = msgpack.packb({}, use_bin_type=True)
    return sum(1 for _ in c._session.get(key, payload=payload, timeout=1.0))


def check_policy(robot: ToyRobot, endpoint: str, table: Path) -> None:
    assert robot.handle_count() == 0

    with client_as("viewer", endpoint) as viewer:
        states: list[bytes] = []
        sub = viewer.subscribe("qbot/qbot/state", states.append)
        assert viewer.alive() == ["qbot"]
        assert viewer.status("qbot")["mode"] == "ready"
        for verb in ("start", "stop", "load"):
            with pytest.raises(AccessDeniedError, match="access denied"):
                viewer.command("qbot", verb, {"table": str(table)} if verb == "load" else None)
        assert raw_command_replies(viewer, "qbot/qbot/cmd/start") == 0
        assert raw_command_replies(viewer, "qbot/qbot/cmd/**") == 0
        assert robot.handle_count() == 0 and robot.mode == "ready"
        deadline = time.monotonic() + 3.0
        while not states and time.monotonic() < deadline:
            time.sleep(0.05)
        sub.undeclare()
        assert states, "a viewer must receive state"

    with client_as(None, endpoint) as stranger:
        assert stranger.alive() == []
        with pytest.raises(AuthenticationError, match="credentials"):
            stranger.status("qbot")
        with pytest.raises(AuthenticationError, match="credentials"):
            stranger.command("qbot", "start")
        assert raw_command_replies(stranger, "qbot/qbot/cmd/start") == 0

    assert robot.handle_count() == 0 and robot.mode == "ready"

    with client_as("operator", endpoint) as operator:
        reply = operator.command("qbot", "start")
        assert reply.ok and reply.mode == "running", reply
        assert operator.command("qbot", "stop").mode == "stopped"
    assert robot.mode == "stopped" and robot.handle_count() == 2


class CountingRobot(ToyRobot):
    def handle_count(self) -> int:
        return len(self.commands)


@pytest.fixture
def ready_robot(tmp_path: Path) -> Iterator[tuple[CountingRobot, Path]]:
    table = tmp_path / "circle.npz"
    table.write_bytes(b"toy")
    robot = CountingRobot()
    robot.table, robot.mode = str(table), "ready"
    yield robot, table


@contextlib.contextmanager
def feeding(telemetry: Telemetry) -> Iterator[None]:
    """Publish a tick every 20 ms while the block runs."""
    stop = threading.Event()

    def feed() -> None:
        seq = 0
        while not stop.wait(0.02):
            telemetry.publish_tick(make_tick(seq))
            seq += 1

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    try:
        yield
    finally:
        stop.set()
        feeder.join(2.0)


def test_peer_acl(tmp_path: Path, ready_robot: tuple[CountingRobot, Path]) -> None:
    robot, table = ready_robot
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    settings = ZenohSettings(
        listen=(endpoint,), config_path=installed("lab-daemon.json5", tmp_path)
    )
    telemetry = Telemetry(settings=settings, status_provider=robot.status, command_handler=robot)
    with telemetry, feeding(telemetry):
        check_policy(robot, endpoint, table)


def test_router_acl(tmp_path: Path, ready_robot: tuple[CountingRobot, Path]) -> None:
    """router.json5 run in a zenoh session of mode router (what zenohd would load)."""
    robot, table = ready_robot
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router_settings = ZenohSettings(
        listen=(endpoint,), config_path=installed("router.json5", tmp_path)
    )
    router = zenoh.open(make_zenoh_config(router_settings))
    try:
        settings = ZenohSettings(
            connect=(endpoint,), config_path=DEPLOY / "daemon-via-router.json5"
        )
        telemetry = Telemetry(
            settings=settings, status_provider=robot.status, command_handler=robot
        )
        with telemetry, feeding(telemetry):
            check_policy(robot, endpoint, table)
    finally:
        router.close()


def test_wrong_password_cannot_connect(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    settings = ZenohSettings(
        listen=(endpoint,), config_path=installed("lab-daemon.json5", tmp_path)
    )
    robot = CountingRobot()
    with Telemetry(settings=settings, status_provider=robot.status, command_handler=robot):
        config = make_zenoh_config(
            ZenohSettings(connect=(endpoint,), config_path=DEPLOY / "operator.json5"), client=True
        )
        config.insert_json5("transport/auth/usrpwd/password", json.dumps("guess"))
        # A client-mode session that cannot authenticate fails to open at all.
        with pytest.raises(zenoh.ZError):
            zenoh.open(config)
        config = make_zenoh_config(ZenohSettings(connect=(endpoint,)), client=True)
        config.insert_json5("transport/auth/usrpwd/user", json.dumps("operator"))
        config.insert_json5("transport/auth/usrpwd/password", json.dumps("guess"))
        session = zenoh.open(config)  # peer mode keeps retrying instead
        try:
            assert list(session.info.peers_zid()) == []
            assert sum(1 for _ in session.get("qbot/qbot/cmd/stop", timeout=0.5)) == 0
        finally:
            session.close()
    assert robot.commands == []
