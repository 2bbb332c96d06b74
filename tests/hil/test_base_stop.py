"""After a fault the base is at rest by its own feedback before the daemon lets go of it:
the commands the simulated firmware executed are the truth."""

from __future__ import annotations

import dataclasses
import threading
import time
from pathlib import Path

import pytest

from drivers.kobuki.commands import BaseControl
from drivers.sim.world import WorldParams, WorldSim
from qbotd.control.table_source import open_table
from qbotd.runtime.service import Service, ServiceResult
from tests.daemon.conftest import Capture
from tests.hil.conftest import hil_config

# One firmware read period plus scheduling: a command sent before the fault, read after.
_IN_FLIGHT_S = 0.05

pytestmark = pytest.mark.system

_TABLE = "builtin:circle_r0.5_T9"


class SlowBaseRig:
    """A world whose firmware executes commands 0.2 s late (as the real base does), and
    the service against it until its first run ends."""

    def __init__(self, tmp_path: Path) -> None:
        params = WorldParams(link_path=str(tmp_path / "kobuki"), kobuki_latency_s=0.2)
        self.world = WorldSim(params)
        self.world.start()
        self.capture = Capture()
        config = hil_config(self.world)
        self.service = Service(
            dataclasses.replace(config, run=dataclasses.replace(config.run, autostart=True)),
            open_table(_TABLE),
            table_name=_TABLE,
            exit_after_run=True,
            install_signals=False,
            extra_outputs=[self.capture],
        )
        self.result: ServiceResult | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        self.result = self.service.run()

    def running(self) -> bool:
        ticks = self.capture.ticks
        return bool(ticks) and ticks[-1].mode == "running"

    def finish(self, timeout_s: float = 40.0) -> ServiceResult:
        self._thread.join(timeout_s)
        assert self.result is not None, "the service did not end"
        return self.result

    def close(self) -> None:
        self.service.request_stop()
        self._thread.join(10.0)
        self.world.stop()


def test_a_fault_lets_go_of_the_base_only_once_its_feedback_shows_it_at_rest(
    tmp_path: Path,
) -> None:
    rig = SlowBaseRig(tmp_path)
    try:
        deadline = time.monotonic() + 15.0
        while not rig.running() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert rig.running()
        time.sleep(0.5)
        rig.world.motive.dropout(2.0)
        result = rig.finish()
        assert result.mode == "fault" and "mocap lost" in result.reason, result.reason
        # The service has closed the base: what the firmware executed is final.
        firmware = rig.world.firmware
        assert firmware.active_command() == BaseControl(0, 0)
        state = rig.world.plant.state()
        assert state.left_mps == 0.0 and state.right_mps == 0.0
        controls = [r.command for r in firmware.received() if isinstance(r.command, BaseControl)]
        assert controls[-1] == BaseControl(0, 0)
    finally:
        rig.close()


def test_after_a_fault_zero_is_commanded_until_the_feedback_shows_the_base_at_rest(
    tmp_path: Path,
) -> None:
    # A base that executes commands 0.2 s late, a bumper fault, and at once a new start:
    # the new run must not drive the base before its feedback shows the wheels at rest.
    from drivers.hal import Pose2D
    from drivers.kobuki.driver import KobukiBase
    from drivers.kobuki.firmware import KobukiFirmware
    from drivers.kobuki.protocol import Bumper
    from drivers.plant import DiffDrivePlant, PlantParams
    from drivers.plant_driver import PlantPoseSource
    from qbotd.config import Config
    from qbotd.runtime.daemon import Daemon, Request

    plant = DiffDrivePlant(PlantParams(), pose=Pose2D(0.4, 0.0, 1.5707963267948966))
    config = Config().replace(
        drive_sink="kobuki", pose_source="odometry", safety__feedback_timeout_s=0.3
    )
    with (
        KobukiFirmware(plant, link_path=tmp_path / "kobuki", command_latency_s=0.2) as fw,
        KobukiBase.from_url(str(tmp_path / "kobuki"), stream_timeout_s=0.3) as base,
    ):
        assert base.wait_online(3.0)
        daemon = Daemon(config, open_table(_TABLE), base, PlantPoseSource(plant))

        def tick_for(seconds: float, until: object = None) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                daemon.tick(time.monotonic())
                if callable(until) and until():
                    return
                time.sleep(0.01)

        assert daemon.apply_now(Request("start"), time.monotonic()) is None
        tick_for(3.0, lambda: daemon.mode.value == "running")
        tick_for(0.5)
        assert daemon.mode.value == "running"
        fw.set_sensors(bumper=int(Bumper.CENTRE))
        tick_for(1.0, lambda: daemon.mode.value == "fault")
        assert daemon.mode.value == "fault"
        fault_s = time.monotonic()
        fw.set_sensors(bumper=0)
        assert daemon.apply_now(Request("start", check_gate=False), time.monotonic()) is None
        rest_s: list[float] = []

        def at_rest() -> bool:
            """Notes when the feedback first shows the base at rest."""
            if not rest_s and base.stopped():
                rest_s.append(time.monotonic())
            return bool(rest_s)

        tick_for(1.5, at_rest)
        assert rest_s, "the feedback never showed the base at rest"
        halted = [
            r
            for r in fw.received()
            if fault_s <= r.stamp_s <= rest_s[0] and isinstance(r.command, BaseControl)
        ]
        # The firmware stamps a command when it reads it, once per 20 ms tick: the last one
        # sent before the fault may be read just after fault_s. From the first zero on,
        # nothing but zero may arrive until the base is at rest.
        first_zero = next((i for i, r in enumerate(halted) if r.command == BaseControl(0, 0)), None)
        assert first_zero is not None, halted[-5:]
        assert all(r.stamp_s <= fault_s + _IN_FLIGHT_S for r in halted[:first_zero]), halted[:5]
        assert all(r.command == BaseControl(0, 0) for r in halted[first_zero:]), halted[-5:]
        tick_for(2.0, lambda: fw.active_command() != BaseControl(0, 0))
        assert fw.active_command() != BaseControl(0, 0), "the new run drives once at rest"
        daemon.apply_now(Request("stop"), time.monotonic())
        daemon.tick(time.monotonic())
