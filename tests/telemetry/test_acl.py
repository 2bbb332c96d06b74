"""The lab configs of deploy/zenoh: viewers and strangers cannot command, operators can."""

from __future__ import annotations

import json
from pathlib import Path

import msgpack
import pytest
import zenoh

from qbotd.telemetry import QbotClient, ZenohSettings
from qbotd.telemetry.config import make_zenoh_config
from qbotd.telemetry.errors import AccessDeniedError, AuthenticationError
from tests.telemetry.live import TABLE, LiveDaemon, free_port, live_config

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
    """A client with the shipped viewer/operator config, or with no credentials (None).

    A refusal is an answer that never comes, so it costs the client's whole timeout: 0.5 s
    for those refused (a status on loopback answers in milliseconds), 1 s for the operator,
    whose start waits for the loop to apply it."""
    path = None if who is None else DEPLOY / f"{who}.json5"
    settings = ZenohSettings(connect=(endpoint,), config_path=path)
    return QbotClient(settings=settings, timeout_s=1.0 if who == "operator" else 0.5)


def raw_command_replies(c: QbotClient, key: str) -> int:
    """Query a command key directly (no matching check) and count replies of any kind."""
    payload = msgpack.packb({}, use_bin_type=True)
    return sum(1 for _ in c._session.get(key, payload=payload, timeout=1.0))


def commands_received(who: str, endpoint: str) -> int:
    """How many command queries reached the daemon, from its status (as ``who`` may ask)."""
    with client_as(who, endpoint) as c:
        count: int = c.status("qbot")["telemetry"]["commands_received"]
        return count


def check_policy(live: LiveDaemon, endpoint: str) -> None:
    """``endpoint``: where clients connect (the daemon itself, or the router)."""
    assert commands_received("viewer", endpoint) == 0

    with client_as("viewer", endpoint) as viewer:
        states: list[bytes] = []
        sub = viewer.subscribe("qbot/qbot/state", states.append)
        assert viewer.alive() == ["qbot"]
        assert viewer.status("qbot")["mode"] == "idle"
        for verb in ("start", "stop", "load"):
            with pytest.raises(AccessDeniedError, match="access denied"):
                viewer.command("qbot", verb, {"table": TABLE} if verb == "load" else None)
        assert raw_command_replies(viewer, "qbot/qbot/cmd/start") == 0
        assert raw_command_replies(viewer, "qbot/qbot/cmd/**") == 0
        assert live.wait_for(lambda: states, 3.0), "a viewer must receive state"
        sub.undeclare()
    assert commands_received("viewer", endpoint) == 0 and live.mode == "idle"

    with client_as(None, endpoint) as stranger:
        assert stranger.alive() == []
        with pytest.raises(AuthenticationError, match="credentials"):
            stranger.status("qbot")
        with pytest.raises(AuthenticationError, match="credentials"):
            stranger.command("qbot", "start")
        assert raw_command_replies(stranger, "qbot/qbot/cmd/start") == 0

    assert commands_received("operator", endpoint) == 0 and live.mode == "idle"
    assert live.daemon.runs == 0 and "starting" not in live.tap.kinds()

    with client_as("operator", endpoint) as operator:
        reply = operator.command("qbot", "start")
        assert reply.ok and reply.mode in ("starting", "running"), reply
        live.wait_mode("running")
        assert operator.command("qbot", "stop").mode == "stopped"
    assert live.mode == "stopped" and commands_received("operator", endpoint) == 2


def test_peer_acl(tmp_path: Path) -> None:
    """lab-daemon.json5 as the daemon's [telemetry] zenoh_config."""
    config = live_config(zenoh_config=installed("lab-daemon.json5", tmp_path))
    with LiveDaemon(config) as live:
        check_policy(live, live.endpoint)


def test_router_acl(tmp_path: Path) -> None:
    """router.json5 run in a zenoh session of mode router (what zenohd would load); the
    daemon connects to it with daemon-via-router.json5."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router_settings = ZenohSettings(
        listen=(endpoint,), config_path=installed("router.json5", tmp_path)
    )
    router = zenoh.open(make_zenoh_config(router_settings))
    try:
        config = live_config(
            zenoh_config=DEPLOY / "daemon-via-router.json5",
            telemetry__listen=(),
            telemetry__connect=(endpoint,),
        )
        with LiveDaemon(config) as live:
            check_policy(live, endpoint)
    finally:
        router.close()  # type: ignore[no-untyped-call]


def test_wrong_password_cannot_connect(tmp_path: Path) -> None:
    config = live_config(zenoh_config=installed("lab-daemon.json5", tmp_path))
    with LiveDaemon(config) as live:
        endpoint = live.endpoint
        config_op = make_zenoh_config(
            ZenohSettings(connect=(endpoint,), config_path=DEPLOY / "operator.json5"), client=True
        )
        config_op.insert_json5("transport/auth/usrpwd/password", json.dumps("guess"))
        # A client-mode session that cannot authenticate fails to open at all.
        with pytest.raises(zenoh.ZError):
            zenoh.open(config_op)
        guess = make_zenoh_config(ZenohSettings(connect=(endpoint,)), client=True)
        guess.insert_json5("transport/auth/usrpwd/user", json.dumps("operator"))
        guess.insert_json5("transport/auth/usrpwd/password", json.dumps("guess"))
        session = zenoh.open(guess)  # peer mode keeps retrying instead
        try:
            assert list(session.info.peers_zid()) == []
            assert sum(1 for _ in session.get("qbot/qbot/cmd/stop", timeout=0.5)) == 0
        finally:
            session.close()  # type: ignore[no-untyped-call]
        assert commands_received("operator", endpoint) == 0
        assert live.daemon.stop_generation() == 0 and live.mode == "idle"
