"""The fleet's access policy (deploy/zenoh/fleet-router.json5) through ``qbotd router``.

Two real daemons (qbot1, qbot2) are clients of a real router process loading the shipped
fleet config with the example credentials; operators, students and viewers are clients with
the shipped client configs. A student commands their own robot and no other; the operator
commands every robot; everyone reads every robot."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from qbotd.runtime.driver_factory import StartupError
from qbotd.telemetry import QbotClient, ZenohSettings
from qbotd.telemetry.errors import AccessDeniedError
from qbotd.telemetry.router import RouterProcess
from tests.telemetry.live import TABLE, LiveDaemon, free_port, live_config
from tests.telemetry.test_acl import raw_command_replies

DEPLOY = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"
PLACES = (  # robot, table, plant start: more than separation_m from the other and its start
    ("qbot1", "builtin:circle_r1.0_T18", (1.0, 0.0, math.pi / 2)),
    ("qbot2", TABLE, (0.4, 0.0, math.pi / 2)),
)


class Fleet:
    """The router's endpoint and the two daemons behind it."""

    def __init__(self, endpoint: str, robots: dict[str, LiveDaemon]) -> None:
        self.endpoint = endpoint
        self.robots = robots

    def client(self, who: str, timeout_s: float = 0.5) -> QbotClient:
        """A client with the shipped config of ``who`` (operator, student, viewer)."""
        settings = ZenohSettings(connect=(self.endpoint,), config_path=DEPLOY / f"{who}.json5")
        return QbotClient(settings=settings, timeout_s=timeout_s)

    def commands_received(self, robot: str) -> int:
        with self.client("viewer") as viewer:
            count: int = viewer.status(robot)["telemetry"]["commands_received"]
            return count


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fleet]:
    text = (DEPLOY / "fleet-router.json5").read_text()
    credentials = DEPLOY / "fleet-credentials.example.txt"
    config = tmp_path_factory.mktemp("fleet") / "fleet-router.json5"
    config.write_text(text.replace("/etc/qbotd/zenoh-credentials.txt", str(credentials)))
    with RouterProcess(f"tcp/127.0.0.1:{free_port()}", config) as router:
        robots: dict[str, LiveDaemon] = {}
        try:
            # apart, each on its own circle: the daemons hear each other ([safety] separation_m)
            for robot, table, start in PLACES:
                daemon_config = live_config(
                    zenoh_config=DEPLOY / "daemon-via-router.json5", telemetry__listen=(),
                    telemetry__connect=(router.endpoint,), daemon__robot_id=robot,
                    plant__start_pose=start,
                )  # fmt: skip
                robots[robot] = LiveDaemon(daemon_config, table=table).start()
            yield Fleet(router.endpoint, robots)
        finally:
            for live in robots.values():
                live.close()
    assert router.returncode == 0, router.stderr_text()


def test_student_commands_their_own_robot_only(fleet: Fleet) -> None:
    qbot1, qbot2 = fleet.robots["qbot1"], fleet.robots["qbot2"]
    with fleet.client("student", timeout_s=1.0) as student:
        assert qbot1.wait_for(lambda: student.alive() == ["qbot1", "qbot2"], 3.0)
        assert student.status("qbot1")["mode"] == "idle"
        states: list[bytes] = []
        sub = student.subscribe("qbot/qbot1/state", states.append)
        assert qbot1.wait_for(lambda: states, 3.0), "a student reads every robot's state"
        sub.undeclare()
        for verb in ("start", "stop"):
            with pytest.raises(AccessDeniedError, match="denied by the router's or the daemon's"):
                student.command("qbot1", verb)  # through the router: its policy may deny
        assert raw_command_replies(student, "qbot/qbot1/cmd/start") == 0
        assert fleet.commands_received("qbot1") == 0 and qbot1.mode == "idle"

        reply = student.command("qbot2", "start")
        assert reply.ok and reply.mode in ("starting", "running"), reply
        qbot2.wait_mode("running")
        assert student.command("qbot2", "stop").mode == "stopped"
    assert qbot1.mode == "idle" and qbot1.daemon.runs == 0


def test_operator_commands_every_robot_viewer_none(fleet: Fleet) -> None:
    qbot1 = fleet.robots["qbot1"]
    with fleet.client("viewer") as viewer:
        assert viewer.status("qbot2")["mode"] in ("idle", "stopped")
        with pytest.raises(AccessDeniedError, match="access denied"):
            viewer.command("qbot1", "start")
    assert fleet.commands_received("qbot1") == 0
    with fleet.client("operator", timeout_s=1.0) as operator:
        reply = operator.command("qbot1", "start")
        assert reply.ok and reply.mode in ("starting", "running"), reply
        qbot1.wait_mode("running")
        assert operator.command("qbot1", "stop").mode == "stopped"
        assert operator.command("qbot2", "stop").ok
    assert fleet.commands_received("qbot1") == 2


def test_a_second_daemon_with_a_taken_id_is_refused(fleet: Fleet) -> None:
    """The daemons' rules let each see the others' liveliness tokens: the id check works
    through the router."""
    config = live_config(
        zenoh_config=DEPLOY / "daemon-via-router.json5", telemetry__listen=(),
        telemetry__connect=(fleet.endpoint,), daemon__robot_id="qbot2", telemetry__id_check_s=0.5,
    )  # fmt: skip
    with pytest.raises(StartupError, match="robot id .qbot2. is already served"):
        LiveDaemon(config).start()
