"""Separation through the fleet router: the daemons, clients of ``qbotd router`` with the
shipped fleet policy (deploy/zenoh/fleet-router.json5) and the example credentials, hear
each other's state, so a start beside another robot is refused there too."""

from __future__ import annotations

from pathlib import Path

from qbotd.telemetry import QbotClient, ZenohSettings
from qbotd.telemetry.router import RouterProcess
from tests.telemetry.live import LiveDaemon, free_port, live_config

DEPLOY = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"


def test_daemons_behind_the_fleet_router_hear_each_other(tmp_path: Path) -> None:
    text = (DEPLOY / "fleet-router.json5").read_text()
    credentials = DEPLOY / "fleet-credentials.example.txt"
    config = tmp_path / "fleet-router.json5"
    config.write_text(text.replace("/etc/qbotd/zenoh-credentials.txt", str(credentials)))
    with RouterProcess(f"tcp/127.0.0.1:{free_port()}", config) as router:
        robots: list[LiveDaemon] = []
        try:
            for robot, start in (("qbot1", (0.4, 0.0, 1.57)), ("qbot2", (0.6, 0.1, 1.57))):
                robots.append(LiveDaemon(live_config(
                    zenoh_config=DEPLOY / "daemon-via-router.json5", telemetry__listen=(),
                    telemetry__connect=(router.endpoint,), daemon__robot_id=robot,
                    plant__start_pose=start,
                )).start())  # fmt: skip
            qbot1 = robots[0]
            heard = qbot1.wait_for(lambda: "neighbour_seen" in qbot1.tap.kinds(), 3.0)
            assert heard, f"qbot1 never heard qbot2 through the router: {qbot1.tap.kinds()}"
            operator = ZenohSettings(
                connect=(router.endpoint,), config_path=DEPLOY / "operator.json5"
            )
            with QbotClient(settings=operator, timeout_s=1.0) as client:
                refused = client.command("qbot1", "start")
            assert refused.error is not None and "from qbot2" in refused.error, refused
            assert qbot1.mode == "idle"
        finally:
            for live in robots:
                live.close()
    assert router.returncode == 0, router.stderr_text()
