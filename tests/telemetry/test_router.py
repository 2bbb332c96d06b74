"""``qbotd router``: a real router process, a real daemon behind it, its errors."""

from __future__ import annotations

import json
import socket
import sys
from pathlib import Path

import pytest

from qbotd.cli.main import main
from qbotd.config import Config
from qbotd.runtime.driver_factory import StartupError
from qbotd.telemetry import QbotClient, ZenohSettings
from qbotd.telemetry.errors import EndpointInUseError, TelemetryConfigError
from qbotd.telemetry.router import (
    RouterError,
    RouterProcess,
    listen_endpoints,
    open_router,
    router_config,
)
from tests.telemetry.live import LiveDaemon, free_port, live_config

DEPLOY = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"
CLIENT = DEPLOY / "client.json5"


def loopback() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


def test_router_process_carries_a_daemon_and_stops_on_sigterm(tmp_path: Path) -> None:
    """The daemon and a client are both clients of the router; SIGTERM ends it cleanly;
    under systemd (NOTIFY_SOCKET) it says READY=1 and STOPPING=1."""
    manager = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    manager.bind(str(tmp_path / "notify"))
    manager.settimeout(1.0)
    env = {"NOTIFY_SOCKET": str(tmp_path / "notify")}
    with manager, RouterProcess(loopback(), stop_timeout_s=3.0, env=env) as router:
        assert manager.recv(4096).startswith(b"READY=1")
        assert router.endpoint.startswith("tcp/127.0.0.1:")
        config = live_config(zenoh_config=CLIENT, telemetry__listen=(),
                             telemetry__connect=(router.endpoint,), daemon__robot_id="qbot7")  # fmt: skip
        with LiveDaemon(config) as live:
            settings = ZenohSettings(connect=(router.endpoint,), config_path=CLIENT)
            with QbotClient(settings=settings, timeout_s=1.0) as client:
                assert live.wait_for(lambda: client.alive() == ["qbot7"], 3.0)
                assert client.status("qbot7")["mode"] == "idle"
        router.close()
        assert manager.recv(4096).startswith(b"STOPPING=1")
    # Exit status 0 means it stopped on the SIGTERM itself (a kill after the wait is -9).
    assert router.returncode == 0, router.stderr_text()
    assert "session" in router.stderr_text() and "joined" in router.stderr_text()


def test_listen_overrides_the_config_and_mode_is_router(tmp_path: Path) -> None:
    endpoint = loopback()
    config = router_config([endpoint], DEPLOY / "router.json5")
    assert listen_endpoints(config) == [endpoint]
    assert json.loads(config.get_json("mode")) == "router"
    # A peer config becomes a router, and keeps its own endpoints without --listen.
    peer = router_config(None, DEPLOY / "peer.json5")
    assert json.loads(peer.get_json("mode")) == "router"
    assert listen_endpoints(peer) == ["tcp/127.0.0.1:7447"]
    assert listen_endpoints(router_config(None, None)) == ["tcp/127.0.0.1:7447"]


def test_busy_port_is_one_line_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    endpoint = loopback()
    first = open_router([endpoint])
    try:
        with pytest.raises(EndpointInUseError, match="already in use"):
            open_router([endpoint])
        assert main(["router", "--listen", endpoint]) == 1
    finally:
        first.close()  # type: ignore[no-untyped-call]
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        f"qbotd router: cannot open the router: {endpoint} is already in use (is another "
        "router or qbotd listening there? choose another endpoint with --listen)"
    )


def test_bad_or_missing_config_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "nope.json5"
    assert main(["router", "--config", str(missing)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"qbotd router: zenoh config file {missing} does not exist"
    )
    bad = tmp_path / "bad.json5"
    bad.write_text('{ mode: "router",\n  listen: { endpoints: [ }\n}\n')
    assert main(["router", "--config", str(bad), "--listen", loopback()]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"qbotd router: zenoh config file {bad}: json5 syntax error at 2:")
    assert "\n" not in err
    assert main(["router", "--listen", "tcp/127.0.0.1:70000"]) == 2
    assert "70000" in capsys.readouterr().err
    with pytest.raises(TelemetryConfigError):
        router_config(["udp/127.0.0.1:70000"], None)


def test_router_process_reports_why_it_did_not_start() -> None:
    """RouterProcess's own wait: a child that ends before READY is reported by its last
    stderr line (the router's errors themselves are the tests above, through main)."""
    process = RouterProcess(loopback())
    process.argv = [sys.executable, "-c", "import sys; sys.exit('qbotd router: no such file')"]
    with pytest.raises(RouterError, match=r"^qbotd router did not get ready: qbotd router: no"):
        process.start()
    assert process.returncode == 1


def test_shipped_router_keeps_robot_ids_unique(tmp_path: Path) -> None:
    """router.json5 as shipped (example credentials), opened by open_router: a second
    daemon serving a robot id already served through the router refuses to start."""
    text = (DEPLOY / "router.json5").read_text()
    credentials = DEPLOY / "credentials.example.txt"
    path = tmp_path / "router.json5"
    path.write_text(text.replace("/etc/qbotd/zenoh-credentials.txt", str(credentials)))
    endpoint = loopback()
    router = open_router([endpoint], path)
    try:

        def config() -> Config:
            return live_config(zenoh_config=DEPLOY / "daemon-via-router.json5",
                               telemetry__listen=(), telemetry__connect=(endpoint,),
                               telemetry__id_check_s=0.5)  # fmt: skip

        taken = pytest.raises(StartupError, match="robot id 'qbot' is already served")
        with LiveDaemon(config()), taken:
            LiveDaemon(config()).start()
    finally:
        router.close()  # type: ignore[no-untyped-call]
